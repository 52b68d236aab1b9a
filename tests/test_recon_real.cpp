// Reconstruction on the real sensor clouds in ../shared/data/real/ (skipped without them): the laptop
// scene through the tracker, its box and floor, both frames corresponding once aligned, and stable
// reconstruction (one face per plane, reproduced by the other frame); the tote's images.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "facet/brep/geometry.hpp"
#include "facet/change/change.hpp"
#include "facet/recon/cloud.hpp"
#include "facet/recon/io.hpp"
#include "facet/recon/reconstruct.hpp"
#include "facet/sensor/camera.hpp"
#include "facet/tracker/tracker.hpp"
#include "recon_test_util.hpp"
#include "test_util.hpp"

using namespace facet;
using namespace facet::recon;

namespace {

using facet::testing::angleBetween;
using facet::testing::debugPng;
using facet::testing::expectValid;
using facet::testing::kDeg;

std::filesystem::path realDir() { return std::filesystem::path(FACET_SHARED_DATA_DIR) / "real"; }

#define SKIP_WITHOUT_REAL_DATA() FACET_SKIP_WITHOUT_DATA(realDir() / "laptop_box_floor_0.pcd")

// Projective point-to-plane ICP: moves `moving` onto `fixed` (both organized, same camera).
Eigen::Isometry3d alignProjective(const OrganizedCloud& fixed, const OrganizedCloud& moving) {
  const sensor::PinholeCamera K = estimateIntrinsics(fixed);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int iter = 0; iter < 20; ++iter) {
    const double max_dist = iter < 5 ? 0.05 : 0.02;
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    for (int v = 2; v < moving.height - 2; v += 3) {
      for (int u = 2; u < moving.width - 2; u += 3) {
        const Eigen::Vector3f& m = moving.at(u, v);
        if (!OrganizedCloud::valid(m)) continue;
        const Eigen::Vector3d p = T * m.cast<double>();
        const int pu = static_cast<int>(std::lround(K.fx * p.x() / p.z() + K.cx));
        const int pv = static_cast<int>(std::lround(K.fy * p.y() / p.z() + K.cy));
        if (pu < 2 || pv < 2 || pu >= fixed.width - 2 || pv >= fixed.height - 2) continue;
        const Eigen::Vector3f& q = fixed.at(pu, pv);
        const Eigen::Vector3f& qx0 = fixed.at(pu - 2, pv);
        const Eigen::Vector3f& qx1 = fixed.at(pu + 2, pv);
        const Eigen::Vector3f& qy0 = fixed.at(pu, pv - 2);
        const Eigen::Vector3f& qy1 = fixed.at(pu, pv + 2);
        if (!q.allFinite() || !qx0.allFinite() || !qx1.allFinite() || !qy0.allFinite() || !qy1.allFinite()) continue;
        const Eigen::Vector3d n = (qx1 - qx0).cast<double>().cross((qy1 - qy0).cast<double>()).normalized();
        if (!n.allFinite() || (p - q.cast<double>()).norm() > max_dist) continue;
        const double r = n.dot(p - q.cast<double>());
        Eigen::Matrix<double, 6, 1> J;
        J << p.cross(n), n;
        A += J * J.transpose();
        b -= J * r;
      }
    }
    const Eigen::Matrix<double, 6, 1> x = A.ldlt().solve(b);
    Eigen::Isometry3d dT = Eigen::Isometry3d::Identity();
    const Eigen::Vector3d w = x.head<3>();
    if (w.norm() > 0) dT.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    dT.translation() = x.tail<3>();
    T = dT * T;
  }
  return T;
}

// η of the change module with looser bounds for a hand-held Kinect-class sensor: 5°, 2 cm, 20 %.
bool correspond(const brep::BRep& F, const brep::Face& f, const brep::BRep& G, const brep::Face& g) {
  return scene::correspond(f, F, g, G, scene::CorrespondenceParams{5.0 * kDeg, 0.02, 0.2});
}

// The whole pipeline on real data: the static laptop scene, frame 0 then frame 1 (the hand-held
// sensor moved; pose from ICP), through the tracker. The scene did not change, so nothing may be
// removed (the data's README states this as the check of a correct pipeline).
TEST(ReconReal, StaticLaptopSceneThroughTheTrackerRemovesNothing) {
  SKIP_WITHOUT_REAL_DATA();
  const OrganizedCloud c0 = loadPcd(realDir() / "laptop_box_floor_0.pcd");
  const OrganizedCloud c1 = loadPcd(realDir() / "laptop_box_floor_1.pcd");
  const Eigen::Isometry3d T_0_1 = alignProjective(c0, c1);
  const sensor::PinholeCamera K = estimateIntrinsics(c0);
  TrackerConfig config;
  config.sensor.camera = sensor::StereoCamera::rectified(K, config.sensor.camera.baseline_m());
  config.sensor.limits.range_min_m = 0.4;  // a Kinect-class sensor, not the N10
  config.sensor.limits.range_max_m = 5.0;
  config.sensor.limits.stereo_check = false;
  config.projector.validation = true;
  SceneTracker tracker(config);
  const ViewReport v0 = tracker.integrate(reconstruct(c0).brep, Eigen::Isometry3d::Identity());
  ASSERT_GT(v0.changes.added.size(), 3u);
  const ViewReport v1 = tracker.integrate(reconstruct(c1, {}, std::nullopt, T_0_1).brep, T_0_1);
  fmt::print("laptop frames through the tracker: view 2 A {} V {} R {} O {}, world {} faces\n", v1.changes.added.size(),
             v1.changes.validated.size(), v1.changes.removed.size(), v1.changes.occluded.size(), v1.world_faces);
  EXPECT_TRUE(v1.changes.removed.empty()) << v1.changes.removed.size() << " faces removed in a static scene";
  EXPECT_GE(v1.changes.validated.size(), v0.changes.added.size() / 2);
  EXPECT_TRUE(tracker.world().validate().empty());
}

}  // namespace

TEST(ReconReal, LaptopBoxFloorGivesThreePerpendicularBoxFacesAndTheFloor) {
  SKIP_WITHOUT_REAL_DATA();
  const OrganizedCloud cloud = loadPcd(realDir() / "laptop_box_floor_0.pcd");
  const ReconstructResult r = reconstruct(cloud);
  debugPng(cloud, r, "laptop_box_floor_0");
  expectValid(r.brep);
  fmt::print("laptop_box_floor_0: {} faces, {:.2f} + {:.2f} ms, dropped {} small / {} invalid, {} repaired\n",
             r.brep.faces().size(), r.segment_ms, r.faces_ms, r.dropped_small, r.dropped_invalid, r.repaired_faces);
  const auto& faces = r.brep.faces();
  // The floor: by far the largest face, seen in a large share of the image.
  const std::size_t valid = checkCloud(cloud);
  ASSERT_FALSE(r.stats.empty());
  EXPECT_GT(static_cast<double>(r.stats.front().pixel_count), 0.4 * static_cast<double>(valid));
  EXPECT_GT(faces.front().area_m2, 1.0);
  // The box: three faces, pairwise neighbours and perpendicular within 5°.
  bool box = false;
  for (std::size_t a = 0; a < faces.size() && !box; ++a) {
    for (std::size_t b = a + 1; b < faces.size() && !box; ++b) {
      for (std::size_t c = b + 1; c < faces.size() && !box; ++c) {
        const brep::Face *fa = &faces[a], *fb = &faces[b], *fc = &faces[c];
        auto perp = [](const brep::Face* x, const brep::Face* y) {
          return std::abs(angleBetween(x->plane.normal, y->plane.normal) - 90.0 * kDeg) <= 5.0 * kDeg;
        };
        if (fa->area_m2 < 0.01 || fb->area_m2 < 0.01 || fc->area_m2 < 0.01) continue;
        if (a == 0) continue;  // the floor is not a box face
        box = perp(fa, fb) && perp(fb, fc) && perp(fa, fc) && r.brep.neighbor(fa->id, fb->id) &&
              r.brep.neighbor(fb->id, fc->id) && r.brep.neighbor(fa->id, fc->id);
        if (box) fmt::print("box faces: {} {} {}\n", fa->id, fb->id, fc->id);
      }
    }
  }
  EXPECT_TRUE(box) << "no three mutually perpendicular neighbouring faces";
}

TEST(ReconReal, TableMugStereoDoesNotCrash) {
  SKIP_WITHOUT_REAL_DATA();
  const OrganizedCloud cloud = loadPcd(realDir() / "table_mug_stereo.pcd");
  const ReconstructResult r = reconstruct(cloud);
  debugPng(cloud, r, "table_mug_stereo");
  expectValid(r.brep);
  fmt::print("table_mug_stereo: {} faces, {:.2f} + {:.2f} ms, largest {} px\n", r.brep.faces().size(), r.segment_ms,
             r.faces_ms, r.stats.empty() ? 0 : r.stats.front().pixel_count);
  EXPECT_GT(r.brep.faces().size(), 0u);
}

TEST(ReconReal, BothLaptopFramesCorrespondOnceAligned) {
  SKIP_WITHOUT_REAL_DATA();
  const OrganizedCloud c0 = loadPcd(realDir() / "laptop_box_floor_0.pcd");
  const OrganizedCloud c1 = loadPcd(realDir() / "laptop_box_floor_1.pcd");
  const Eigen::Isometry3d T_0_1 = alignProjective(c0, c1);
  fmt::print("ICP frame 1 -> 0: |t| = {:.1f} mm, angle {:.2f} deg\n", 1e3 * T_0_1.translation().norm(),
             Eigen::AngleAxisd(T_0_1.linear()).angle() / kDeg);
  const ReconstructResult r0 = reconstruct(c0);
  const ReconstructResult r1 = reconstruct(c1, {}, std::nullopt, T_0_1);  // frame 1 expressed in frame 0
  expectValid(r0.brep);
  expectValid(r1.brep);
  int large = 0, matched = 0;
  for (const auto& g : r1.brep.faces()) {
    if (g.area_m2 < 0.03) continue;
    ++large;
    bool any = false;
    for (const auto& f : r0.brep.faces()) any = any || correspond(r0.brep, f, r1.brep, g);
    matched += any ? 1 : 0;
    if (!any) fmt::print("  frame-1 face {} ({:.3f} m2) has no match in frame 0\n", g.id, g.area_m2);
  }
  ASSERT_GE(large, 4);
  EXPECT_GE(matched, 0.9 * large) << matched << " of " << large << " large faces correspond";
}

// ---- Stable reconstruction on real clouds: one face per plane, and the same face again ----

namespace {

// A face lies on a reference plane when its normal is within 6° of it and its centroid within 3 cm: loose
// enough for the noise of a far Kinect wall, tight enough to keep the box's perpendicular sides apart.
bool onPlane(const brep::Plane& p, const brep::Face& f) {
  return angleBetween(p.normal, f.plane.normal) <= 6.0 * kDeg && std::abs(p.signedDistance(f.centroid)) <= 0.03;
}

// Faces grouped by plane, largest face first: a face joins the first group whose plane (its largest
// face's) it lies on. "Faces per plane" is the size of a group.
struct PlaneGroup {
  brep::Plane plane;
  std::vector<brep::FaceId> faces;
  double area_m2 = 0.0;
};
std::vector<PlaneGroup> planeGroups(const brep::BRep& b) {
  std::vector<const brep::Face*> order;
  for (const auto& f : b.faces()) order.push_back(&f);
  std::sort(order.begin(), order.end(),
            [](const brep::Face* x, const brep::Face* y) { return x->area_m2 > y->area_m2; });
  std::vector<PlaneGroup> groups;
  for (const brep::Face* f : order) {
    auto it = std::find_if(groups.begin(), groups.end(), [&](const PlaneGroup& g) { return onPlane(g.plane, *f); });
    if (it == groups.end()) it = groups.insert(groups.end(), PlaneGroup{f->plane, {}, 0.0});
    it->faces.push_back(f->id);
    it->area_m2 += f->area_m2;
  }
  return groups;
}

// "n faces" for every plane group of at least min_area_m2, largest first; and the number of such groups.
std::string describeGroups(const std::vector<PlaneGroup>& groups, double min_area_m2) {
  std::string s;
  for (const auto& g : groups) {
    if (g.area_m2 >= min_area_m2) s += fmt::format(" {:.2f}m2:{}", g.area_m2, g.faces.size());
  }
  return s;
}
int facesOnPlaneGroups(const std::vector<PlaneGroup>& groups, double min_area_m2, int& planes) {
  int faces = 0;
  planes = 0;
  for (const auto& g : groups) {
    if (g.area_m2 < min_area_m2) continue;
    ++planes;
    faces += static_cast<int>(g.faces.size());
  }
  return faces;
}

// How much of a face of view A view B reproduces as one face: A's pixels of the face are moved into B's
// camera (T_B_A) and looked up in B's face-ID image, where B measured the same depth there (elsewhere B
// saw something else or nothing: no evidence either way). `best` counts the pixels of the one face of B
// that covers most of them.
struct Reproduction {
  std::size_t seen = 0;  // pixels B measured at the same depth
  std::size_t best = 0;
  brep::FaceId best_face = brep::kNoFace;
  double share() const { return seen == 0 ? 0.0 : static_cast<double>(best) / static_cast<double>(seen); }
};
std::map<brep::FaceId, Reproduction> reproduction(const OrganizedCloud& ca, const ReconstructResult& ra,
                                                  const OrganizedCloud& cb, const ReconstructResult& rb,
                                                  const Eigen::Isometry3d& T_B_A) {
  const sensor::PinholeCamera K = cb.intrinsics ? *cb.intrinsics : estimateIntrinsics(cb);
  const SegmentationParams sp;
  std::map<std::pair<brep::FaceId, brep::FaceId>, std::size_t> pairs;
  std::map<brep::FaceId, Reproduction> out;
  for (std::size_t i = 0; i < ca.points.size(); ++i) {
    const brep::FaceId fa = ra.labels[i];
    if (fa == brep::kNoFace || !OrganizedCloud::valid(ca.points[i])) continue;
    const Eigen::Vector3d p = T_B_A * ca.points[i].cast<double>();
    const int u = static_cast<int>(std::lround(K.fx * p.x() / p.z() + K.cx));
    const int v = static_cast<int>(std::lround(K.fy * p.y() / p.z() + K.cy));
    if (p.z() <= 0 || u < 0 || v < 0 || u >= cb.width || v >= cb.height) continue;
    const Eigen::Vector3f& q = cb.at(u, v);
    if (!OrganizedCloud::valid(q)) continue;
    if (std::abs(q.z() - p.z()) > std::max(0.01, 3.0 * (sp.sigma_min_m + sp.sigma_k_per_m * p.z() * p.z()))) continue;
    ++out[fa].seen;
    const brep::FaceId fb =
        rb.labels[static_cast<std::size_t>(v) * static_cast<std::size_t>(cb.width) + static_cast<std::size_t>(u)];
    if (fb != brep::kNoFace) ++pairs[{fa, fb}];
  }
  for (const auto& [key, n] : pairs) {
    Reproduction& r = out[key.first];
    if (n > r.best) {
      r.best = n;
      r.best_face = key.second;
    }
  }
  return out;
}

// The same in 3D, from the B-Reps alone (both in one frame): the share of a face's area that the one face
// of B overlapping it most covers, B's faces (within 10° and 5 cm of its plane) projected into its plane.
std::map<brep::FaceId, Reproduction> polygonReproduction(const brep::BRep& a, const brep::BRep& b) {
  std::vector<brep::FacePolygon> pb;
  for (std::size_t j = 0; j < b.faces().size(); ++j) pb.push_back(brep::facePolygon(b, static_cast<brep::Index>(j)));
  std::map<brep::FaceId, Reproduction> out;
  for (std::size_t i = 0; i < a.faces().size(); ++i) {
    const brep::Face& f = a.faces()[i];
    const brep::FacePolygon fa = brep::facePolygon(a, static_cast<brep::Index>(i));
    Reproduction& r = out[f.id];
    r.seen = static_cast<std::size_t>(std::lround(1e6 * brep::area(fa.polygon)));  // mm²
    for (std::size_t j = 0; j < b.faces().size(); ++j) {
      const brep::Face& g = b.faces()[j];
      if (angleBetween(f.plane.normal, g.plane.normal) > 10.0 * kDeg ||
          std::abs(f.plane.signedDistance(g.centroid)) > 0.05) {
        continue;
      }
      auto project = [&](const brep::Ring2& ring) {
        brep::Ring2 out2;
        for (const auto& q : ring) out2.push_back(fa.frame.toPlane(pb[j].frame.toWorld(q)));
        return out2;
      };
      brep::Polygon2 q{project(pb[j].polygon.outer), {}};
      for (const auto& h : pb[j].polygon.holes) q.holes.push_back(project(h));
      const auto common = static_cast<std::size_t>(std::lround(1e6 * brep::totalArea(brep::intersect(fa.polygon, q))));
      if (common > r.best) {
        r.best = common;
        r.best_face = g.id;
      }
    }
  }
  return out;
}

// Area-weighted mean share over the faces of at least min_area_m2, and the smallest share among them.
std::pair<double, double> meanAndMinShare(const brep::BRep& a, const std::map<brep::FaceId, Reproduction>& rep,
                                          double min_area_m2) {
  double wsum = 0.0, sum = 0.0, lo = 1.0;
  for (const auto& f : a.faces()) {
    if (f.area_m2 < min_area_m2) continue;
    const auto it = rep.find(f.id);
    const double s = it == rep.end() ? 0.0 : it->second.share();
    wsum += f.area_m2;
    sum += f.area_m2 * s;
    lo = std::min(lo, s);
  }
  return {wsum > 0 ? sum / wsum : 0.0, lo};
}

// The box: three mutually perpendicular (within 5°) neighbouring faces of at least 0.01 m², not the floor.
std::optional<std::array<brep::FaceId, 3>> findBox(const brep::BRep& b, brep::FaceId floor) {
  const auto& faces = b.faces();
  auto perp = [](const brep::Face& x, const brep::Face& y) {
    return std::abs(angleBetween(x.plane.normal, y.plane.normal) - 90.0 * kDeg) <= 5.0 * kDeg;
  };
  for (std::size_t a = 0; a < faces.size(); ++a) {
    for (std::size_t c1 = a + 1; c1 < faces.size(); ++c1) {
      for (std::size_t c2 = c1 + 1; c2 < faces.size(); ++c2) {
        const brep::Face &fa = faces[a], &fb = faces[c1], &fc = faces[c2];
        if (fa.id == floor || fb.id == floor || fc.id == floor) continue;
        if (fa.area_m2 < 0.01 || fb.area_m2 < 0.01 || fc.area_m2 < 0.01) continue;
        if (perp(fa, fb) && perp(fb, fc) && perp(fa, fc) && b.neighbor(fa.id, fb.id) && b.neighbor(fb.id, fc.id) &&
            b.neighbor(fa.id, fc.id)) {
          return std::array<brep::FaceId, 3>{fa.id, fb.id, fc.id};
        }
      }
    }
  }
  return std::nullopt;
}

const brep::Face& largestFace(const brep::BRep& b) {
  return *std::max_element(b.faces().begin(), b.faces().end(),
                           [](const brep::Face& x, const brep::Face& y) { return x.area_m2 < y.area_m2; });
}

OrganizedCloud loadTote(const char* name) {
  const auto dir = realDir() / "tote_suction";
  const DepthImage16 d = loadDepthPng(dir / fmt::format("{}.depth.png", name));
  return cloudFromDepth(d.data, d.width, d.height, loadIntrinsics(dir / "intrinsics.txt"), 0.0001);
}

}  // namespace

// The target of stable reconstruction: the floor and each box side are one face in both laptop frames, and
// at least 80 % of each of them is reproduced as one face by the other frame (frame 1 moved onto frame 0 by
// the ICP pose).
TEST(ReconReal, LaptopFloorAndBoxSidesAreOneFaceReproducedByTheOtherFrame) {
  SKIP_WITHOUT_REAL_DATA();
  const OrganizedCloud c0 = loadPcd(realDir() / "laptop_box_floor_0.pcd");
  const OrganizedCloud c1 = loadPcd(realDir() / "laptop_box_floor_1.pcd");
  const Eigen::Isometry3d T_0_1 = alignProjective(c0, c1);
  const ReconstructParams params;
  const ReconstructResult r0 = reconstruct(c0, params);
  const ReconstructResult r1 = reconstruct(c1, params, std::nullopt, T_0_1);  // frame 1's B-Rep in frame 0
  debugPng(c0, r0, "stable_laptop_0");
  debugPng(c1, r1, "stable_laptop_1");
  expectValid(r0.brep);
  expectValid(r1.brep);
  const brep::Face& floor = largestFace(r0.brep);
  const auto box = findBox(r0.brep, floor.id);
  ASSERT_TRUE(box.has_value()) << "no box in frame 0";
  std::vector<std::pair<std::string, brep::FaceId>> refs{{"floor", floor.id}};
  for (int k = 0; k < 3; ++k) refs.emplace_back(fmt::format("box side {}", k), (*box)[static_cast<std::size_t>(k)]);

  const auto rep01 = reproduction(c0, r0, c1, r1, T_0_1.inverse());
  const auto rep10 = reproduction(c1, r1, c0, r0, T_0_1);
  const auto poly01 = polygonReproduction(r0.brep, r1.brep);
  const auto poly10 = polygonReproduction(r1.brep, r0.brep);
  for (const auto& [name, id] : refs) {
    const brep::Face& ref = r0.brep.face(id);
    const bool is_floor = name == "floor";  // clang 14 does not capture structured bindings
    // Faces on the reference plane near it (a box side's plane also cuts through the rest of the room).
    auto count = [&](const brep::BRep& b, brep::FaceId& one) {
      int n = 0;
      for (const auto& f : b.faces()) {
        if (!onPlane(ref.plane, f) || (!is_floor && (f.centroid - ref.centroid).norm() > 0.5)) continue;
        ++n;
        if (one == brep::kNoFace || f.area_m2 > b.face(one).area_m2) one = f.id;
      }
      return n;
    };
    brep::FaceId in0 = brep::kNoFace, in1 = brep::kNoFace;
    const int n0 = count(r0.brep, in0), n1 = count(r1.brep, in1);
    ASSERT_NE(in1, brep::kNoFace) << name << " not found in frame 1";
    const Reproduction a = rep01.count(in0) ? rep01.at(in0) : Reproduction{};
    const Reproduction b = rep10.count(in1) ? rep10.at(in1) : Reproduction{};
    const Reproduction pa = poly01.at(in0), pb = poly10.at(in1);
    fmt::print(
        "laptop {}: faces on its plane: frame 0 {}, frame 1 {}; reproduced as one face: by area 0->1 {:.1f} %, "
        "1->0 {:.1f} % ({:.3f} m2); by pixels 0->1 {:.1f} % of {} px, 1->0 {:.1f} % of {} px\n",
        name, n0, n1, 100 * pa.share(), 100 * pb.share(), 1e-6 * static_cast<double>(pa.seen), 100 * a.share(), a.seen,
        100 * b.share(), b.seen);
    EXPECT_EQ(n0, 1) << name << " is " << n0 << " faces in frame 0";
    EXPECT_EQ(n1, 1) << name << " is " << n1 << " faces in frame 1";
    EXPECT_GE(pa.share(), 0.8) << name << ": frame 1 reproduces only " << pa.share() << " of its area as one face";
    EXPECT_GE(pb.share(), 0.8) << name << ": frame 0 reproduces only " << pb.share() << " of its area as one face";
    // Pixels: the per-pixel borders of a small box side (≈ 2000 px) differ by a pixel or two between the
    // frames and the ICP pose is good to about a pixel, so the share by pixels is a little lower.
    EXPECT_GE(a.share(), 0.75) << name << ": frame 1 reproduces only " << a.share() << " of its pixels as one face";
    EXPECT_GE(b.share(), 0.75) << name << ": frame 0 reproduces only " << b.share() << " of its pixels as one face";
    EXPECT_GT(a.seen, 1000u) << name;
  }
  const auto [mean01, min01] = meanAndMinShare(r0.brep, rep01, 0.03);
  const auto [mean10, min10] = meanAndMinShare(r1.brep, rep10, 0.03);
  const auto [pmean01, pmin01] = meanAndMinShare(r0.brep, poly01, 0.03);
  const auto [pmean10, pmin10] = meanAndMinShare(r1.brep, poly10, 0.03);
  fmt::print(
      "laptop faces >= 0.03 m2 reproduced as one face (area-weighted mean, min): by area 0->1 {:.1f} % {:.1f} %, "
      "1->0 {:.1f} % {:.1f} %; by pixels 0->1 {:.1f} % {:.1f} %, 1->0 {:.1f} % {:.1f} %; {} / {} faces\n",
      100 * pmean01, 100 * pmin01, 100 * pmean10, 100 * pmin10, 100 * mean01, 100 * min01, 100 * mean10, 100 * min10,
      r0.brep.faces().size(), r1.brep.faces().size());
}

// Faces per plane on every real cloud, and the tote's empty and full images (same camera) reproducing each
// other's tote faces. Prints the figures docs/reconstruction.md quotes.
TEST(ReconReal, FacesPerPlaneOnTheRealClouds) {
  SKIP_WITHOUT_REAL_DATA();
  struct View {
    std::string name;
    OrganizedCloud cloud;
  };
  std::vector<View> views{{"laptop_box_floor_0", loadPcd(realDir() / "laptop_box_floor_0.pcd")},
                          {"laptop_box_floor_1", loadPcd(realDir() / "laptop_box_floor_1.pcd")},
                          {"table_mug_stereo", loadPcd(realDir() / "table_mug_stereo.pcd")},
                          {"tote_empty", loadTote("empty")},
                          {"tote_full", loadTote("full")}};
  std::vector<ReconstructResult> results;
  for (const View& v : views) {
    const ReconstructParams params;
    std::vector<double> ms;
    ReconstructResult r;
    for (int k = 0; k < 3; ++k) {
      r = reconstruct(v.cloud, params);
      ms.push_back(r.segment_ms + r.faces_ms);
    }
    std::sort(ms.begin(), ms.end());
    debugPng(v.cloud, r, "planes_" + v.name);
    expectValid(r.brep);
    const auto groups = planeGroups(r.brep);
    int planes = 0;
    const int faces = facesOnPlaneGroups(groups, 0.02, planes);
    fmt::print("{}: {} faces, {:.1f} ms; {} planes of >= 0.02 m2 hold {} faces (area:faces){}\n", v.name,
               r.brep.faces().size(), ms[1], planes, faces, describeGroups(groups, 0.02));
    EXPECT_GE(planes, 2) << v.name << ": every real cloud holds at least two planes of >= 0.02 m2 (measured 2-8)";
    EXPECT_LE(faces, 2 * planes) << v.name << ": at most two faces per large plane (measured 1-2)";
    // The laptop scene's planes (floor, box, keyboard, walls) are one face each: no mosaic, no seam.
    if (v.name.starts_with("laptop")) {
      EXPECT_EQ(faces, planes) << v.name << ": a plane is cut into several faces";
    }
    results.push_back(std::move(r));
  }
  const auto rep_ef =
      reproduction(views[3].cloud, results[3], views[4].cloud, results[4], Eigen::Isometry3d::Identity());
  const auto rep_fe =
      reproduction(views[4].cloud, results[4], views[3].cloud, results[3], Eigen::Isometry3d::Identity());
  const auto [mean_ef, min_ef] = meanAndMinShare(results[3].brep, rep_ef, 0.005);
  const auto [mean_fe, min_fe] = meanAndMinShare(results[4].brep, rep_fe, 0.005);
  fmt::print(
      "tote faces >= 0.005 m2 reproduced as one face (area-weighted mean, min): empty->full {:.1f} % {:.1f} %, "
      "full->empty {:.1f} % {:.1f} %\n",
      100 * mean_ef, 100 * min_ef, 100 * mean_fe, 100 * min_fe);
  // Measured 42.7 % and 68.1 %: the tote's walls are cut differently in the two frames (why this pair
  // is in the data), so only the mean is held, with a few points of slack; the minimum is 0 (a wall
  // patch the objects hide).
  EXPECT_GE(mean_ef, 0.38);
  EXPECT_GE(mean_fe, 0.63);
}
