// The simulated recogniser: η-matches of placed ground-truth models against the world model.
#include "facet/sim/recognizer.hpp"

#include <fmt/format.h>

#include <cmath>
#include <random>

namespace facet::sim {
namespace {

// Cheap tests before η (which intersects polygons): normals and plane distance.
bool maybe(const brep::Face& f, const brep::Face& g, const scene::CorrespondenceParams& eta) {
  if (f.plane.normal.dot(g.plane.normal) < std::cos(eta.normal_angle_max_rad)) return false;
  if (std::abs(f.plane.signedDistance(g.centroid)) > eta.plane_distance_max_m &&
      std::abs(g.plane.signedDistance(f.centroid)) > eta.plane_distance_max_m)
    return false;
  return true;
}

std::string key(const PlacedObject& p) { return fmt::format("{}#{}", p.object, p.version); }

}  // namespace

ObjectMatch matchObject(const PlacedObject& placed, const brep::BRep& world, const scene::CorrespondenceParams& eta) {
  ObjectMatch m;
  for (const auto& g : placed.faces_world.faces()) {
    m.total_area_m2 += g.area_m2;
    for (const auto& f : world.faces()) {
      if (f.working_surface || !maybe(f, g, eta)) continue;
      if (scene::correspond(f, world, g, placed.faces_world, eta)) {
        m.model_faces.push_back(g.id);
        m.matched_area_m2 += g.area_m2;
        break;
      }
    }
  }
  return m;
}

std::vector<brep::FaceId> explainedFaces(const PlacedObject& placed, const brep::BRep& world,
                                         const scene::CorrespondenceParams& eta) {
  std::vector<brep::FaceId> out;
  for (const auto& f : world.faces()) {
    for (const auto& g : placed.faces_world.faces()) {
      if (maybe(f, g, eta) && scene::correspond(f, world, g, placed.faces_world, eta)) {
        out.push_back(f.id);
        break;
      }
    }
  }
  return out;
}

std::uint32_t SimulatedRecognizer::idOf(const PlacedObject& p) {
  const auto [it, inserted] = ids_.emplace(key(p), static_cast<std::uint32_t>(ids_.size() + 1));
  return it->second;
}

std::string SimulatedRecognizer::placementOf(std::uint32_t id) const {
  for (const auto& [k, v] : ids_) {
    if (v == id) return k;
  }
  return "?";
}

std::vector<scene::Hypothesis> SimulatedRecognizer::recognize(const brep::BRep& world,
                                                              const std::vector<PlacedObject>& candidates,
                                                              const scene::CorrespondenceParams& eta,
                                                              std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<scene::Hypothesis> out;
  for (const auto& p : candidates) {
    const ObjectMatch m = matchObject(p, world, eta);
    const bool enough = static_cast<int>(m.model_faces.size()) >= params_.min_faces &&
                        m.matched_area_m2 >= params_.min_area_fraction * m.total_area_m2;
    const double miss = unit(rng), dx = gauss(rng), dy = gauss(rng), dyaw = gauss(rng);
    if (!enough || miss < params_.miss_rate) continue;
    scene::Hypothesis h;
    h.id = idOf(p);
    h.model = p.model;
    // Shift in the table plane and turn about the object's own vertical axis.
    h.T_world_model = Eigen::Translation3d(params_.position_sigma_m * dx, params_.position_sigma_m * dy, 0.0) *
                      p.T_world_object * Eigen::AngleAxisd(params_.yaw_sigma_rad * dyaw, Eigen::Vector3d::UnitZ());
    out.push_back(h);
  }
  return out;
}

std::vector<scene::Hypothesis> SimulatedRecognizer::groundTruth(const std::vector<PlacedObject>& present) {
  std::vector<scene::Hypothesis> out;
  for (const auto& p : present) {
    scene::Hypothesis h;
    h.id = idOf(p);
    h.model = p.model;
    h.T_world_model = p.T_world_object;
    out.push_back(h);
  }
  return out;
}

}  // namespace facet::sim
