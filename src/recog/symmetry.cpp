// The symmetry group of a closed model (rotations that map it onto itself) and pose error modulo it.
#include "recog/internal.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace facet::recog {
namespace {

constexpr double kTol = 1e-6;  // metres and unit-vector components: the models are exact

bool mapsOntoItself(const brep::BRep& model, const Eigen::Isometry3d& S) {
  const auto& vs = model.vertices();
  for (const auto& v : vs) {
    const Eigen::Vector3d w = S * v.position;
    const bool hit =
        std::any_of(vs.begin(), vs.end(), [&](const brep::Vertex& u) { return (u.position - w).norm() < kTol; });
    if (!hit) return false;
  }
  for (const auto& f : model.faces()) {
    const Eigen::Vector3d n = S.linear() * f.plane.normal, c = S * f.centroid;
    const bool hit = std::any_of(model.faces().begin(), model.faces().end(), [&](const brep::Face& g) {
      return (g.plane.normal - n).norm() < kTol && (g.centroid - c).norm() < kTol &&
             std::abs(g.area_m2 - f.area_m2) < kTol;
    });
    if (!hit) return false;
  }
  return true;
}

}  // namespace

std::vector<Eigen::Isometry3d> symmetryGroup(const brep::BRep& model) {
  std::vector<Eigen::Isometry3d> group{Eigen::Isometry3d::Identity()};
  const auto& faces = model.faces();
  if (faces.size() < 2 || model.vertices().empty()) return group;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& v : model.vertices()) c += v.position;
  c /= static_cast<double>(model.vertices().size());
  // Reference faces: the first face, and the first face not parallel to it.
  const brep::Face& f0 = faces[0];
  const auto it = std::find_if(faces.begin(), faces.end(), [&](const brep::Face& f) {
    return f0.plane.normal.cross(f.plane.normal).norm() > 1e-3;
  });
  if (it == faces.end()) return group;
  const brep::Face& f1 = *it;
  const double cos01 = f0.plane.normal.dot(f1.plane.normal);
  auto alike = [](const brep::Face& a, const brep::Face& b) {
    return std::abs(a.area_m2 - b.area_m2) < kTol && a.holes.size() == b.holes.size();
  };
  for (const auto& g0 : faces) {
    if (!alike(f0, g0)) continue;
    for (const auto& g1 : faces) {
      if (&g1 == &g0 || !alike(f1, g1) || std::abs(g0.plane.normal.dot(g1.plane.normal) - cos01) > kTol) continue;
      Eigen::Isometry3d S = Eigen::Isometry3d::Identity();
      S.linear() = detail::frameRotation(f0.plane.normal, f1.plane.normal, g0.plane.normal, g1.plane.normal);
      S.translation() = c - S.linear() * c;
      if ((S.linear() - Eigen::Matrix3d::Identity()).norm() < 1e-9) continue;  // identity: listed first
      if (mapsOntoItself(model, S)) group.push_back(S);
    }
  }
  return group;
}

std::optional<Eigen::Vector3d> revolutionAxis(const std::vector<Eigen::Isometry3d>& symmetries) {
  for (const auto& S : symmetries) {
    const Eigen::AngleAxisd r(S.linear());
    if (r.angle() > 1e-9 && r.angle() <= kRevolutionAngleMax_rad + 1e-9) return r.axis();
  }
  return std::nullopt;
}

PoseError poseError(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth,
                    const std::vector<Eigen::Isometry3d>& symmetries, const Eigen::Vector3d& reference) {
  PoseError e;
  e.translation_m = (estimate * reference - truth * reference).norm();
  // A surface of revolution: only where its axis points counts (the tessellation's turn does not).
  if (const auto axis = revolutionAxis(symmetries)) {
    const Eigen::Vector3d a = estimate.linear() * *axis;
    e.rotation_rad = std::numbers::pi;
    for (const auto& S : symmetries) {
      const Eigen::Vector3d b = (truth * S).linear() * *axis;
      e.rotation_rad = std::min(e.rotation_rad, std::acos(std::clamp(a.dot(b), -1.0, 1.0)));
    }
    return e;
  }
  e.rotation_rad = Eigen::AngleAxisd(estimate.linear().transpose() * truth.linear()).angle();
  for (const auto& S : symmetries) {
    const Eigen::Matrix3d R = (truth * S).linear();
    e.rotation_rad = std::min(e.rotation_rad, Eigen::AngleAxisd(estimate.linear().transpose() * R).angle());
  }
  return e;
}

}  // namespace facet::recog
