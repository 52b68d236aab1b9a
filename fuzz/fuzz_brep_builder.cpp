// B-Rep builder fed with random planar polygons (holes, degenerate, self-intersecting, overlapping,
// duplicate IDs, on a 1 cm grid so that vertices and edges coincide often): build() either throws
// facet::Error or returns a valid B-Rep; buildDroppingConflicts() never throws for valid BuildParams
// and returns a valid one holding every face it does not list as dropped; both survive triangulation
// and a JSON round trip without an error. Invalid BuildParams (1 input in 64) are refused by both.
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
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
        case 0:
          return {u, v, c};
        case 1:
          return {c, u, v};
        case 2:
          return {u, c, v};
        default:
          return {u, v, in.coord()};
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

// An accepted model is checked outside any try: a facet::Error here is a broken promise.
void checkAccepted(const facet::brep::BRep& model, const char* how) {
  facet::fuzz::expectValid(model.validate(), how);
  facet::fuzz::expectNoError([&] { (void)facet::brep::triangulate(model); }, "triangulate() refused a valid B-Rep");
  const std::string once = facet::brep::toJson(model);
  const std::string twice = facet::fuzz::expectNoError([&] { return facet::brep::toJson(facet::brep::fromJson(once)); },
                                                       "fromJson() refused what toJson() wrote");
  FACET_FUZZ_EXPECT(twice == once, "JSON round trip changed the B-Rep");
}

// One tolerance out of its documented range.
facet::brep::BuildParams invalidParams(facet::fuzz::ByteReader& in) {
  facet::brep::BuildParams p;
  const double bad[] = {-1e-3, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                        1e-12};
  switch (in.below(3)) {
    case 0:
      p.snap_tol_m = bad[in.below(4)];
      break;
    case 1:
      p.planarity_tol_m = bad[in.below(3)];
      break;
    default:
      p.min_area_m2 = bad[in.below(3)];
      break;
  }
  return p;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  facet::fuzz::ByteReader in(data, size);
  const std::uint8_t head = in.byte();  // low 2 bits: the snap tolerance; all 6 high bits set: invalid params
  const bool valid_params = (head >> 2) != 0x3F;
  facet::brep::BuildParams params;
  const double snaps[] = {1e-4, 1e-3, 5e-3, 1e-8};
  params.snap_tol_m = snaps[head % 4];
  if (!valid_params) params = invalidParams(in);
  const std::vector<FaceInput> faces = decodeFaces(in);

  std::optional<facet::brep::BRep> built;
  try {
    built = facet::brep::BRep::build(faces, params);
  } catch (const facet::Error& e) {
    facet::fuzz::expectMessage(e);
  }
  std::vector<std::pair<facet::brep::FaceId, std::string>> dropped;
  if (!valid_params) {
    FACET_FUZZ_EXPECT(!built, "build() accepted invalid BuildParams");
    bool refused = false;
    try {
      (void)facet::brep::BRep::buildDroppingConflicts(faces, params, dropped);
    } catch (const facet::Error& e) {
      facet::fuzz::expectMessage(e);
      refused = true;
    }
    FACET_FUZZ_EXPECT(refused, "buildDroppingConflicts() accepted invalid BuildParams");
    return 0;
  }
  if (built) checkAccepted(*built, "build() returned a B-Rep that fails validate()");

  const facet::brep::BRep kept =
      facet::fuzz::expectNoError([&] { return facet::brep::BRep::buildDroppingConflicts(faces, params, dropped); },
                                 "buildDroppingConflicts() threw for valid BuildParams");
  FACET_FUZZ_EXPECT(kept.faces().size() + dropped.size() == faces.size(), "buildDroppingConflicts lost a face");
  if (built) {
    FACET_FUZZ_EXPECT(dropped.empty() && facet::brep::toJson(kept) == facet::brep::toJson(*built),
                      "buildDroppingConflicts() and build() disagree on input build() accepts");
  }
  checkAccepted(kept, "buildDroppingConflicts() returned a B-Rep that fails validate()");
  return 0;
}
