#pragma once
// Internal to src/brep: the step that turns welded loops into half-edges, shared by the builders.
#include "facet/brep/brep.hpp"

namespace facet::brep {

struct FaceRecord {
  FaceInput attributes;  // id always set; loops unused
  Plane plane;
  std::vector<std::vector<Index>> loops;  // [0] outer (counter-clockwise about the normal), then holes
};

struct BRepAccess {
  /// With `conflicts`, a face whose directed edge another face already uses is reported there (by
  /// record index) instead of throwing, and the result must be discarded.
  static BRep assemble(std::vector<Eigen::Vector3d> vertices, const std::vector<FaceRecord>& records,
                       const BuildParams& params, std::vector<std::size_t>* conflicts = nullptr);
};

}  // namespace facet::brep
