// Recognition on real sensor data (../shared/data/real/; skipped without it): the carton box of the
// laptop scene, a model of its measured size among distractors, recognised on the reconstruction of
// each of the two frames with the floor as the working surface.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numbers>
#include <optional>
#include <string>

#include "facet/brep/database.hpp"
#include "facet/brep/io.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/gpu/projector.hpp"
#include "facet/recog/recognizer.hpp"
#include "facet/recon/cloud.hpp"
#include "facet/recon/io.hpp"
#include "facet/recon/reconstruct.hpp"
#include "facet/tracker/tracker.hpp"
#include "test_util.hpp"

using namespace facet;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::filesystem::path realDir() { return std::filesystem::path(FACET_SHARED_DATA_DIR) / "real"; }

double angleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0));
}

// The floor: the largest face, its normal turned towards the camera (the origin of the camera
// frame), i.e. up.
brep::Plane floorPlane(const brep::BRep& scene) {
  const auto& floor = *std::max_element(scene.faces().begin(), scene.faces().end(),
                                        [](const brep::Face& a, const brep::Face& b) { return a.area_m2 < b.area_m2; });
  brep::Plane p = floor.plane;
  if (p.signedDistance(Eigen::Vector3d::Zero()) < 0) p = {-p.normal, -p.offset_m};
  return p;
}

double segmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

// Closest approach of two faces' outer boundaries (vertices to edges, both ways).
double boundaryGap(const brep::BRep& scene, const brep::Face& f, const brep::Face& g) {
  const auto pf = scene.loopPoints(f.outer), pg = scene.loopPoints(g.outer);
  double gap = std::numeric_limits<double>::infinity();
  for (const auto* pair : {&pf, &pg}) {
    const auto& points = *pair;
    const auto& ring = pair == &pf ? pg : pf;
    for (const auto& p : points) {
      for (std::size_t i = 0; i < ring.size(); ++i)
        gap = std::min(gap, segmentDistance(p, ring[i], ring[(i + 1) % ring.size()]));
    }
  }
  return gap;
}

// The box as the reconstruction sees it: its three visible faces (perpendicular within 5°, each
// over 100 cm², not the floor, pairwise neighbours or within 2 cm of each other: in frame 1 a
// sliver face sits in the corner between the two sides), the top one first.
struct MeasuredBox {
  std::array<brep::FaceId, 3> faces{};               // top, side a, side b
  std::array<Eigen::Vector3d, 3> axes;               // their normals: up, a, b
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  // along a, along b, height
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // the centre of the measured box region
};

std::optional<MeasuredBox> measureBox(const brep::BRep& scene, const brep::Plane& floor) {
  const auto& faces = scene.faces();
  auto perpendicular = [](const brep::Face& x, const brep::Face& y) {
    return std::abs(angleBetween(x.plane.normal, y.plane.normal) - 90.0 * kDeg) <= 5.0 * kDeg;
  };
  auto adjacent = [&](const brep::Face& x, const brep::Face& y) {
    return scene.neighbor(x.id, y.id) || boundaryGap(scene, x, y) < 0.02;
  };
  auto isFloor = [&](const brep::Face& x) {
    return angleBetween(x.plane.normal, floor.normal) < 5.0 * kDeg && std::abs(floor.signedDistance(x.centroid)) < 0.02;
  };
  for (std::size_t a = 0; a < faces.size(); ++a) {
    for (std::size_t b = a + 1; b < faces.size(); ++b) {
      for (std::size_t c = b + 1; c < faces.size(); ++c) {
        std::array<const brep::Face*, 3> f{&faces[a], &faces[b], &faces[c]};
        if (std::any_of(f.begin(), f.end(), [&](const brep::Face* x) { return x->area_m2 < 0.01 || isFloor(*x); }))
          continue;
        if (!perpendicular(*f[0], *f[1]) || !perpendicular(*f[1], *f[2]) || !perpendicular(*f[0], *f[2])) continue;
        if (!adjacent(*f[0], *f[1]) || !adjacent(*f[1], *f[2]) || !adjacent(*f[0], *f[2])) continue;
        std::sort(f.begin(), f.end(), [&](const brep::Face* x, const brep::Face* y) {
          return x->plane.normal.dot(floor.normal) > y->plane.normal.dot(floor.normal);
        });
        MeasuredBox box;
        for (std::size_t k = 0; k < 3; ++k) {
          box.faces[k] = f[k]->id;
          box.axes[k] = f[k]->plane.normal;
        }
        // Along a side's normal the box runs from that side's plane (fitted to all its points) back
        // to the farthest boundary point of the other two faces (their far edges). The height is
        // the top face's centroid above the floor plane.
        Eigen::Vector3d centre = f[0]->centroid - 0.5 * floor.signedDistance(f[0]->centroid) * floor.normal;
        for (std::size_t k = 1; k < 3; ++k) {
          const Eigen::Vector3d& n = box.axes[k];
          double far = std::numeric_limits<double>::infinity();
          for (std::size_t o = 0; o < 3; ++o) {
            if (o == k) continue;
            for (const auto& p : scene.loopPoints(f[o]->outer)) far = std::min(far, n.dot(p));
          }
          box.size_m[static_cast<Eigen::Index>(k - 1)] = f[k]->plane.offset_m - far;
          centre += (0.5 * (far + f[k]->plane.offset_m) - n.dot(centre)) * n;
        }
        box.size_m.z() = floor.signedDistance(f[0]->centroid);
        box.centre = centre;
        return box;
      }
    }
  }
  return std::nullopt;
}

// What the carton tests check, plainly: no tape measurement came with the data, so the carton's size is
// not an independent truth. It is read off the reconstructions by measureBox, this file's own
// measurement (three mutually perpendicular neighbouring faces on the floor: their planes and traced
// boundaries), and the recogniser is checked to find a carton of that size where measureBox found it.
// That holds the recogniser's search, pose and scoring against the scene it is given; an error of the
// reconstruction's planes that both share goes unseen here (test_recon's real-data checks hold the
// planes and boundaries). The measurements that fix the size:
//   frame 0 (faces 2 top, 5, 6): 253.7 x 166.8 x 85.6 mm
//   frame 1 (faces 3 top, 6, 8): 249.4 x 165.7 x 85.0 mm
// and taken as their mean, rounded to mm: 252 x 166 x 85 mm (width x depth x height). The extents of
// the faces' segment pixels along the same normals read 5-9 mm more (263 / 257 x 175 x 93 / 92 mm):
// the mixed pixels along the box's silhouette, so the planes and the traced boundaries are used.
constexpr double kCartonWidth_m = 0.252, kCartonDepth_m = 0.166, kCartonHeight_m = 0.085;

brep::ObjectModel boxModel(const std::string& name, const Eigen::Vector3d& size_m) {
  return brep::ObjectModel::fromBRep(name, brep::BRep::build(brep::shapes::box(size_m)));
}

}  // namespace

namespace {

struct Frame {
  recon::OrganizedCloud cloud;
  recon::ReconstructResult recon;
  brep::Plane floor;
  MeasuredBox box;
};

Frame loadFrame(const std::string& name) {
  Frame f;
  f.cloud = recon::loadPcd(realDir() / name);
  f.recon = recon::reconstruct(f.cloud);
  f.floor = floorPlane(f.recon.brep);
  const auto box = measureBox(f.recon.brep, f.floor);
  if (!box) throw Error(name + ": no three perpendicular neighbouring box faces in the reconstruction");
  f.box = *box;
  return f;
}

void printScene(const brep::BRep& scene) {
  for (const auto& f : scene.faces()) {
    if (f.area_m2 < 0.002) continue;
    fmt::print("  face {:3}: {:7.1f} cm², normal ({:6.3f} {:6.3f} {:6.3f}), offset {:6.3f} m, {} neighbours\n", f.id,
               1e4 * f.area_m2, f.plane.normal.x(), f.plane.normal.y(), f.plane.normal.z(), f.plane.offset_m,
               scene.neighbors(f.id).size());
  }
}

// The view's evidence for the see-through check, as the tracker gives it: the scene projected from the
// camera at the origin (the scene is in the camera frame) with a consumer camera's limits.
struct RealView {
  scene::Projection current;
  recog::ViewEvidence evidence;
  RealView(const brep::BRep& scene, const sensor::PinholeCamera& K, double baseline_m, double range_min_m,
           double range_max_m, gpu::Projector& projector) {
    sensor::SensorLimits limits;
    limits.range_min_m = range_min_m;
    limits.range_max_m = range_max_m;
    limits.stereo_check = false;
    current = projector.project(scene, sensor::StereoCamera::rectified(K, baseline_m), evidence.T_world_cam, limits);
    evidence.camera = K;
    evidence.current = &current;
  }
  RealView(const RealView&) = delete;  // evidence points into it
  RealView& operator=(const RealView&) = delete;
};

}  // namespace

// The measurement of kCartonWidth_m etc. (see there), repeated on both frames: how far it may drift.
TEST(RecogReal, MeasuresTheCartonOnBothFrames) {
  FACET_SKIP_WITHOUT_DATA(realDir() / "laptop_box_floor_0.pcd");
  for (const char* name : {"laptop_box_floor_0.pcd", "laptop_box_floor_1.pcd"}) {
    const Frame f = loadFrame(name);
    const Eigen::Vector3d& s = f.box.size_m;
    fmt::print(
        "{}: box faces {} (top), {}, {}: {:.1f} x {:.1f} x {:.1f} mm (side a x side b x height), centre "
        "({:.3f} {:.3f} {:.3f}) m\n",
        name, f.box.faces[0], f.box.faces[1], f.box.faces[2], 1e3 * s[0], 1e3 * s[1], 1e3 * s[2], f.box.centre.x(),
        f.box.centre.y(), f.box.centre.z());
    // The sides' order is the reconstruction's; the carton's width is the longer one.
    const double width = std::max(s[0], s[1]), depth = std::min(s[0], s[1]);
    EXPECT_NEAR(width, kCartonWidth_m, 0.006) << name;
    EXPECT_NEAR(depth, kCartonDepth_m, 0.006) << name;
    EXPECT_NEAR(s[2], kCartonHeight_m, 0.006) << name;
  }
}

// The carton among distractors: data/objects' cube_60, box_flat, box_tall and l_block, and boxes of
// 0.7 and 1.4 times its size. On each frame exactly one carton, upright on the floor, where the box
// was measured, and no distractor. The current view is the frame itself (camera at the origin), so
// the see-through check runs too.
TEST(RecogReal, FindsTheCartonAndNoDistractorOnBothFrames) {
  FACET_SKIP_WITHOUT_DATA(realDir() / "laptop_box_floor_0.pcd");
  const Eigen::Vector3d carton(kCartonWidth_m, kCartonDepth_m, kCartonHeight_m);
  brep::ObjectDatabase db;
  db.add(boxModel("carton", carton));
  const brep::ObjectDatabase objects =
      brep::ObjectDatabase::load(std::filesystem::path(FACET_SOURCE_DIR) / "data" / "objects");
  for (const char* name : {"cube_60", "box_flat", "box_tall", "l_block"}) db.add(objects.at(name));
  db.add(boxModel("carton_0.7", 0.7 * carton));
  db.add(boxModel("carton_1.4", 1.4 * carton));
  const recog::Recognizer recognizer(db);
  const auto projector = gpu::makeProjector({.cpu_fallback = true, .validation = true});

  auto check = [&](const char* name) {
    SCOPED_TRACE(name);
    const Frame f = loadFrame(name);
    const brep::BRep& scene = f.recon.brep;
    // A Kinect-class sensor (the limits of test_recon's tracker run), intrinsics from the cloud.
    const RealView view(scene, recon::estimateIntrinsics(f.cloud), 0.075, 0.4, 5.0, *projector);
    const auto found = recognizer.recognize(scene, f.floor, &view.evidence);
    // The scene alone, without the see-through check, gives the carton too and nothing else.
    std::vector<std::string> blind;
    for (const auto& r : recognizer.recognize(scene, f.floor)) blind.push_back(r.hypothesis.model);
    fmt::print("{}: without the view: [{}]\n", name, fmt::join(blind, ", "));
    EXPECT_EQ(blind, std::vector<std::string>{"carton"});
    fmt::print("{}: {} scene faces, floor normal ({:.3f} {:.3f} {:.3f}); {} hypotheses\n", name, scene.faces().size(),
               f.floor.normal.x(), f.floor.normal.y(), f.floor.normal.z(), found.size());
    for (const auto& r : found) {
      const Eigen::Vector3d t = r.hypothesis.T_world_model.translation();
      fmt::print(
          "  #{} {}: at ({:.3f} {:.3f} {:.3f}) m, coverage {:.2f}, {} model faces, area {:.3f} m², violation "
          "{:.3f}, see-through {:.3f}, rms {:.4f} m, on table {}, explained faces [{}]\n",
          r.hypothesis.id, r.hypothesis.model, t.x(), t.y(), t.z(), r.score.coverage, r.score.explained_model_faces,
          r.score.explained_area_m2, r.score.violation, r.score.see_through, r.score.rms_m, r.score.on_table,
          fmt::join(r.explained_faces, " "));
    }
    std::vector<const recog::Recognition*> cartons;
    for (const auto& r : found) {
      if (r.hypothesis.model == "carton") cartons.push_back(&r);
      EXPECT_EQ(r.hypothesis.model, "carton") << "a distractor was recognised: " << r.hypothesis.model;
    }
    if (cartons.size() != 1) printScene(scene);
    ASSERT_EQ(cartons.size(), 1u) << "expected exactly one carton";
    const Eigen::Isometry3d& T = cartons.front()->hypothesis.T_world_model;
    const Eigen::Vector3d up = T.linear().col(2);
    EXPECT_LT(angleBetween(up, f.box.axes[0]), 5.0 * kDeg) << "the placed top is not parallel to the box's top face";
    EXPECT_LT(angleBetween(up, f.floor.normal), 5.0 * kDeg) << "the placed carton is not upright on the floor";
    EXPECT_LT(std::abs(f.floor.signedDistance(T.translation())), 0.015)
        << "the placed carton does not rest on the floor";
    const Eigen::Vector3d centre = T * Eigen::Vector3d(0, 0, 0.5 * kCartonHeight_m);
    fmt::print(
        "  carton: top {:.1f}° from the box's top face, {:.1f}° from the floor normal, origin {:.1f} mm off the "
        "floor, centre {:.1f} mm from the measured one\n",
        angleBetween(up, f.box.axes[0]) / kDeg, angleBetween(up, f.floor.normal) / kDeg,
        1e3 * f.floor.signedDistance(T.translation()), 1e3 * (centre - f.box.centre).norm());
    EXPECT_LT((centre - f.box.centre).norm(), 0.03)
        << "placed centre (" << centre.transpose() << ") vs measured (" << f.box.centre.transpose() << ")";
    EXPECT_TRUE(cartons.front()->score.on_table);
    for (const brep::FaceId id : f.box.faces) {
      EXPECT_TRUE(
          std::binary_search(cartons.front()->explained_faces.begin(), cartons.front()->explained_faces.end(), id))
          << "box face " << id << " is not explained by the carton";
    }
  };
  check("laptop_box_floor_0.pcd");
  check("laptop_box_floor_1.pcd");
}

// A real negative: scenes that hold none of the database's objects, recognised against the whole
// database (data/objects, 25 polyhedral models and the can, mug and bowl): the empty tote, the full
// tote (socks, tape, toothbrushes, a glass: none of them a model), and three frames of the shelf bin (a
// tissue box, books, a bag: none a model either; reconstructed as the tracker does for that camera,
// calib/tracker_sr300.json). Box-like walls, floors and the tissue box must not be taken for a model:
// no hypothesis at all, with the view's see-through check on as the tracker runs it.
TEST(RecogReal, NothingIsHypothesisedInScenesWithoutAModel) {
  FACET_SKIP_WITHOUT_DATA(realDir() / "tote_suction" / "empty.depth.png");
  const brep::ObjectDatabase db =
      brep::ObjectDatabase::load(std::filesystem::path(FACET_SOURCE_DIR) / "data" / "objects");
  ASSERT_GE(db.size(), 25u);
  const recog::Recognizer recognizer(db);
  const auto projector = gpu::makeProjector({.cpu_fallback = true, .validation = true});
  const TrackerConfig sr300 =
      TrackerConfig::fromFile(std::filesystem::path(FACET_SOURCE_DIR) / "calib" / "tracker_sr300.json");
  struct Scene {
    std::string name;
    std::filesystem::path depth, intrinsics;
  };
  const std::filesystem::path tote = realDir() / "tote_suction", bin = realDir() / "apc_shelf";
  const Scene scenes[] = {{"tote empty", tote / "empty.depth.png", tote / "intrinsics.txt"},
                          {"tote full", tote / "full.depth.png", tote / "intrinsics.txt"},
                          {"shelf bin frame 0", bin / "frame-000000.depth.png", bin / "intrinsics.txt"},
                          {"shelf bin frame 7", bin / "frame-000007.depth.png", bin / "intrinsics.txt"},
                          {"shelf bin frame 14", bin / "frame-000014.depth.png", bin / "intrinsics.txt"}};
  std::size_t scene_faces = 0;
  for (const Scene& sc : scenes) {
    SCOPED_TRACE(sc.name);
    const recon::DepthImage16 d = recon::loadDepthPng(sc.depth);
    sensor::PinholeCamera K = recon::loadIntrinsics(sc.intrinsics);
    K.width = d.width;
    K.height = d.height;
    const recon::OrganizedCloud cloud = recon::cloudFromDepth(d.data, d.width, d.height, K, 0.0001);
    const recon::ReconstructResult rec = recon::reconstruct(cloud, sr300.reconstruction);
    const brep::BRep& scene = rec.brep;
    scene_faces += scene.faces().size();
    const RealView view(scene, K, 0.05, 0.2, 3.0, *projector);
    const auto found = recognizer.recognize(scene, std::nullopt, &view.evidence);
    fmt::print("{}: {} faces, {} hypotheses\n", sc.name, scene.faces().size(), found.size());
    for (const auto& r : found) {
      ADD_FAILURE() << sc.name << ": hypothesised " << r.hypothesis.model << " (coverage " << r.score.coverage << ", "
                    << r.score.explained_model_faces << " model faces, rms " << r.score.rms_m << " m)";
    }
  }
  EXPECT_GE(scene_faces, 5u * 5u) << "setup: the scenes must hold faces for the recogniser to be tested at all";
}
