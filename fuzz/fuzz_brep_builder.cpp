// B-Rep builder fed with random planar polygons (holes, degenerate, self-intersecting, overlapping,
// on a 1 cm grid so that vertices and edges coincide often): build() either throws facet::Error or
// returns a valid B-Rep; buildDroppingConflicts() always returns a valid one; both survive
// triangulation and a JSON round trip.
#include <cstdint>
#include <string>
#include <vector>

#include "facet/brep/brep.hpp"
#include "facet/brep/geometry.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "fuzz_util.hpp"

namespace {

using facet::brep::FaceInput;

std::vector<FaceInput> decodeFaces(facet::fuzz::ByteReader& in) {
  std::vector<FaceInput> faces(static_cast<std::size_t>(1 + in.below(6)));
  for (FaceInput& f : faces) {
    const int frame = in.below(4);  // 0: z = c, 1: x = c, 2: y = c, 3: free 3D points
    const double c = in.coord();
    auto point = [&](double u, double v) -> Eigen::Vector3d {
      switch (frame) {
        case 0: return {u, v, c};
        case 1: return {c, u, v};
        case 2: return {u, c, v};
        default: return {u, v, in.coord()};
      }
    };
    auto loop = [&](int n) {
      std::vector<Eigen::Vector3d> pts;
      for (int i = 0; i < n; ++i) {
        const double u = in.coord();
        const double v = in.coord();
        pts.push_back(point(u, v));
      }
      return pts;
    };
    f.outer = loop(in.below(12) + (in.below(8) == 0 ? 0 : 3));  // sometimes fewer than 3 points
    const int holes = in.below(3);
    for (int h = 0; h < holes; ++h) f.holes.push_back(loop(3 + in.below(6)));
    if (in.below(4) == 0) f.id = static_cast<facet::brep::FaceId>(in.below(8));  // duplicates happen
    if (frame == 0 && in.below(2) == 0) f.plane = facet::brep::Plane{Eigen::Vector3d::UnitZ(), c};
    f.working_surface = in.below(8) == 0;
  }
  return faces;
}

void checkAccepted(const facet::brep::BRep& model, const char* how) {
  facet::fuzz::expectValid(model.validate(), how);
  const auto mesh = facet::brep::triangulate(model);
  (void)mesh;
  const std::string once = facet::brep::toJson(model);
  FACET_FUZZ_EXPECT(facet::brep::toJson(facet::brep::fromJson(once)) == once, "JSON round trip changed the B-Rep");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  facet::fuzz::ByteReader in(data, size);
  facet::brep::BuildParams params;
  const double snaps[] = {1e-4, 1e-3, 5e-3, 1e-8};
  params.snap_tol_m = snaps[in.below(4)];
  const std::vector<FaceInput> faces = decodeFaces(in);
  try {
    checkAccepted(facet::brep::BRep::build(faces, params), "build() returned a B-Rep that fails validate()");
  } catch (const facet::Error&) {
  }
  std::vector<std::pair<facet::brep::FaceId, std::string>> dropped;
  facet::brep::BRep kept;
  try {
    kept = facet::brep::BRep::buildDroppingConflicts(faces, params, dropped);
  } catch (const facet::Error&) {
    return 0;  // only for input no face of which can be kept apart (e.g. duplicate IDs)
  }
  FACET_FUZZ_EXPECT(kept.faces().size() + dropped.size() == faces.size(), "buildDroppingConflicts lost a face");
  checkAccepted(kept, "buildDroppingConflicts() returned a B-Rep that fails validate()");
  return 0;
}
