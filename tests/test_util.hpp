#pragma once
// Helpers shared by the test binaries.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>
#include <type_traits>

#include "facet/core/error.hpp"

namespace facet::testing {

/// Runs f and returns the facet::Error message ("" when nothing was thrown).
template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const facet::Error& e) {
    return e.what();
  }
  return "";
}

/// True where the shared data must be present (CI sets FACET_REQUIRE_SHARED_DATA=1: it has
/// ../shared), so that a test that needs it fails there instead of skipping.
inline bool sharedDataRequired() {
  const char* v = std::getenv("FACET_REQUIRE_SHARED_DATA");
  return v != nullptr && std::string(v) != "" && std::string(v) != "0";
}

// One field after a write/read round trip: the test set it to a non-default value, and it reads back.
template <typename T>
void expectRoundTripped(const char* name, const T& back, const T& set, const T& fresh) {
  EXPECT_NE(set, fresh) << name << ": the test must set a value other than the default";
  if constexpr (std::is_floating_point_v<T>) {
    EXPECT_DOUBLE_EQ(back, set) << name << " did not round-trip";
  } else {
    EXPECT_EQ(back, set) << name << " did not round-trip";
  }
}

/// The camera pose T moved by `rot_deg` about `axis` and `trans_m` along `dir`, both in the camera
/// frame: the pose a robot would report for a camera that is at T.
inline Eigen::Isometry3d offsetPose(const Eigen::Isometry3d& T, const Eigen::Vector3d& axis, double rot_deg,
                                    const Eigen::Vector3d& dir, double trans_m) {
  Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
  E.linear() = Eigen::AngleAxisd(rot_deg * std::numbers::pi / 180.0, axis.normalized()).toRotationMatrix();
  E.translation() = trans_m * dir.normalized();
  return T * E;
}

}  // namespace facet::testing

/// Skips the test, saying which file is missing, where `data_file` (a file under ../shared/data) is
/// absent; fails instead where the data is required (facet::testing::sharedDataRequired()).
#define FACET_SKIP_WITHOUT_DATA(data_file)                                                                       \
  if (const std::filesystem::path facet_data_path_ = (data_file); !std::filesystem::exists(facet_data_path_)) {  \
    if (::facet::testing::sharedDataRequired()) {                                                                \
      FAIL() << "shared data required (FACET_REQUIRE_SHARED_DATA) but not found: " << facet_data_path_.string(); \
    }                                                                                                            \
    GTEST_SKIP() << "shared data not found: " << facet_data_path_.string() << " (../shared/data/)";              \
  }
