#pragma once
// Helpers of the reconstruction tests (test_recon.cpp, test_recon_real.cpp): degrees, the angle
// between two directions, the pictures FACET_RECON_PNG asks for, and a B-Rep's validity as a check.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>

#include "facet/brep/brep.hpp"
#include "facet/recon/cloud.hpp"
#include "facet/recon/io.hpp"
#include "facet/recon/reconstruct.hpp"

namespace facet::testing {

inline constexpr double kDeg = std::numbers::pi / 180.0;

inline double angleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0));
}

// With FACET_RECON_PNG=DIR set, the tests leave pictures of their segments there.
inline void debugPng(const recon::OrganizedCloud& cloud, const recon::ReconstructResult& r, const std::string& name) {
  if (const char* dir = std::getenv("FACET_RECON_PNG"))
    recon::saveSegmentsPng(cloud, r, std::filesystem::path(dir) / (name + ".png"));
}

inline void expectValid(const brep::BRep& b) {
  const auto violations = b.validate();
  EXPECT_TRUE(violations.empty()) << (violations.empty() ? "" : violations.front().message);
}

}  // namespace facet::testing
