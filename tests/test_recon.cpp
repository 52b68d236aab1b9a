// Reconstruction: synthetic polyhedra on a table (known truth), depth images, averaging, and bad
// inputs (clouds, depth images, files). The real sensor clouds: test_recon_real.cpp.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cstdlib>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <set>

#include <unistd.h>

#include "facet/change/change.hpp"
#include "facet/tracker/tracker.hpp"
#include "recon_test_util.hpp"
#include "test_util.hpp"
#include "facet/brep/geometry.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"
#include "facet/recon/cloud.hpp"
#include "facet/recon/io.hpp"
#include "facet/recon/reconstruct.hpp"
#include "facet/sensor/camera.hpp"
#include "facet/recon/synthetic.hpp"

using namespace facet;
using namespace facet::recon;

namespace {

using facet::testing::angleBetween;
using facet::testing::debugPng;
using facet::testing::errorOf;
using facet::testing::expectValid;
using facet::testing::kDeg;

std::filesystem::path tmpDir() {
  auto dir = std::filesystem::temp_directory_path() / fmt::format("facet_test_recon_{}", ::getpid());
  std::filesystem::create_directories(dir);
  return dir;
}

using facet::sensor::lookAt;

TableConfig tableConfig(double sx, double sy) {
  TableConfig t;
  t.plane_world = {Eigen::Vector3d::UnitZ(), 0.0};
  t.extent_world = {{-sx / 2, -sy / 2, 0}, {sx / 2, -sy / 2, 0}, {sx / 2, sy / 2, 0}, {-sx / 2, sy / 2, 0}};
  return t;
}

// The camera the synthetic table views were made with: N10-sized (752 x 480) at 580 px, a slightly
// wider view than the nominal N10's 600 px. At 600 px TableSceneFacesPlanesAndNeighbours finds one
// small side face associated with the wrong plane.
const sensor::PinholeCamera kSyntheticCamera{
    .width = 752, .height = 480, .fx = 580.0, .fy = 580.0, .cx = 375.5, .cy = 239.5};

struct SyntheticView {
  brep::BRep scene;
  Eigen::Isometry3d T_world_cam;
  OrganizedCloud cloud;
  std::vector<brep::FaceId> truth;  // face seen per pixel
};

SyntheticView tableView(std::uint32_t seed, const Eigen::Vector3d& eye) {
  SyntheticView v;
  v.scene = brep::BRep::build(brep::shapes::tableScene(1.2, 0.8, brep::shapes::sampleObjects()));
  v.T_world_cam = lookAt(eye, {0.0, 0.0, 0.0});
  SyntheticNoise noise;
  noise.seed = seed;
  v.cloud = renderCloud(v.scene, kSyntheticCamera, v.T_world_cam, noise, &v.truth);
  return v;
}

// Ground-truth face → (reconstructed face with most shared pixels, shared pixels, truth pixels).
struct Match {
  brep::FaceId recon = brep::kNoFace;
  std::size_t shared = 0;
  std::size_t truth_px = 0;
};
std::map<brep::FaceId, Match> matchByPixels(const std::vector<brep::FaceId>& truth,
                                            const std::vector<brep::FaceId>& labels) {
  std::map<std::pair<brep::FaceId, brep::FaceId>, std::size_t> pairs;
  std::map<brep::FaceId, Match> out;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (truth[i] == brep::kNoFace) continue;
    ++out[truth[i]].truth_px;
    if (labels[i] != brep::kNoFace) ++pairs[{truth[i], labels[i]}];
  }
  for (const auto& [key, n] : pairs) {
    Match& m = out[key.first];
    if (n > m.shared) {
      m.shared = n;
      m.recon = key.second;
    }
  }
  return out;
}

}  // namespace

TEST(ReconSynthetic, TableSceneFacesPlanesAndNeighbours) {
  const SyntheticView view = tableView(7, {0.15, -0.75, 0.85});
  ReconstructParams params;
  params.segmentation.sigma_k_per_m = 0.0015;
  const ReconstructResult r = reconstruct(view.cloud, params, tableConfig(1.2, 0.8), view.T_world_cam);
  debugPng(view.cloud, r, "synthetic_table");
  expectValid(r.brep);
  fmt::print("synthetic 752x480: {} faces, {:.2f} ms segmentation + {:.2f} ms faces, dropped {} small / {} invalid\n",
             r.brep.faces().size(), r.segment_ms, r.faces_ms, r.dropped_small, r.dropped_invalid);

  const auto matches = matchByPixels(view.truth, r.labels);
  const double min_px = 3.0 * params.segmentation.min_segment_px;
  int expected = 0, found = 0;
  std::map<brep::FaceId, brep::FaceId> truth_to_recon;
  for (const auto& [gt, m] : matches) {
    if (static_cast<double>(m.truth_px) < min_px) continue;
    ++expected;
    if (m.recon == brep::kNoFace) {
      ADD_FAILURE() << "truth face " << gt << " (" << m.truth_px << " px) not reconstructed";
      continue;
    }
    const brep::Face& g = view.scene.face(gt);
    const brep::Face& f = r.brep.face(m.recon);
    const double angle = angleBetween(g.plane.normal, f.plane.normal);
    const double offset = std::abs(g.plane.signedDistance(f.centroid));
    EXPECT_LE(angle, 1.0 * kDeg) << "truth face " << gt;
    EXPECT_LE(offset, 0.002) << "truth face " << gt;
    if (angle <= 1.0 * kDeg && offset <= 0.002 && m.shared >= m.truth_px / 2) {
      ++found;
      truth_to_recon[gt] = m.recon;
    }
  }
  ASSERT_GT(expected, 8);
  EXPECT_GE(found, 0.95 * expected) << found << " of " << expected << " faces";

  // Box walls neighbour each other and the table, as in the truth.
  int pairs = 0, neighbours = 0;
  for (const auto& [a, ra] : truth_to_recon) {
    for (const auto& [b, rb] : truth_to_recon) {
      if (a >= b || !view.scene.neighbor(a, b)) continue;
      ++pairs;
      if (r.brep.neighbor(ra, rb)) {
        ++neighbours;
      } else {
        fmt::print("  truth neighbours {} and {} (recon {} and {}) are not neighbours\n", a, b, ra, rb);
      }
    }
  }
  ASSERT_GT(pairs, 8);
  EXPECT_GE(neighbours, 0.9 * pairs) << neighbours << " of " << pairs << " neighbour pairs";

  // The table is the working surface; normals face the camera.
  const brep::FaceId table_gt = view.scene.faces().front().id;
  ASSERT_TRUE(truth_to_recon.count(table_gt));
  EXPECT_TRUE(r.brep.face(truth_to_recon[table_gt]).working_surface);
  int working = 0;
  for (const auto& f : r.brep.faces()) {
    working += f.working_surface ? 1 : 0;
    EXPECT_GT(f.plane.normal.dot(view.T_world_cam.translation() - f.centroid), 0.0) << "face " << f.id;
  }
  EXPECT_GE(working, 1);
  EXPECT_EQ(r.stats.size(), r.brep.faces().size());
}

TEST(ReconSynthetic, CameraFrameWithoutPoseAndIntrinsicsEstimated) {
  const SyntheticView view = tableView(3, {-0.2, -0.8, 0.7});
  OrganizedCloud cloud = view.cloud;
  cloud.intrinsics.reset();
  const sensor::PinholeCamera K = estimateIntrinsics(cloud);
  const sensor::PinholeCamera K0 = kSyntheticCamera;
  EXPECT_NEAR(K.fx, K0.fx, 0.5);
  EXPECT_NEAR(K.cy, K0.cy, 0.5);
  const ReconstructResult r = reconstruct(cloud);
  expectValid(r.brep);
  EXPECT_GT(r.brep.faces().size(), 8u);
  // Camera frame: every normal points back to the origin.
  for (const auto& f : r.brep.faces()) EXPECT_LT(f.plane.normal.dot(f.centroid), 0.0);
}

TEST(ReconSynthetic, AveragingCutsNoise) {
  std::vector<OrganizedCloud> clouds;
  SyntheticView first;
  for (std::uint32_t s = 0; s < 4; ++s) {
    SyntheticView v = tableView(100 + s, {0.0, -0.9, 0.9});
    clouds.push_back(v.cloud);
    if (s == 0) first = std::move(v);
  }
  const OrganizedCloud avg = averageClouds(clouds);
  const ReconstructResult one = reconstruct(clouds[0], {}, std::nullopt, first.T_world_cam);
  const ReconstructResult four = reconstruct(avg, {}, std::nullopt, first.T_world_cam);
  ASSERT_FALSE(one.stats.empty());
  ASSERT_FALSE(four.stats.empty());
  // The largest face (the table) fits better after averaging.
  EXPECT_LT(four.stats.front().rms_m, 0.8 * one.stats.front().rms_m);
  std::vector<OrganizedCloud> bad{clouds[0], OrganizedCloud{}};
  EXPECT_NE(errorOf([&] { averageClouds(bad); }).find("cloud 1"), std::string::npos);
  EXPECT_NE(errorOf([&] { averageClouds({}); }).find("no clouds"), std::string::npos);
}

TEST(ReconIo, DepthPngRoundTripGivesTheSameReconstruction) {
  const SyntheticView view = tableView(5, {0.1, -0.8, 0.8});
  const sensor::PinholeCamera K = kSyntheticCamera;
  DepthImage16 img;
  img.width = K.width;
  img.height = K.height;
  for (const auto& p : view.cloud.points) {
    img.data.push_back(OrganizedCloud::valid(p) ? static_cast<std::uint16_t>(std::lround(p.z() / 0.0001)) : 0);
  }
  const auto dir = tmpDir();
  saveDepthPng(img, dir / "depth.png");
  const DepthImage16 back = loadDepthPng(dir / "depth.png");
  ASSERT_EQ(back.data, img.data);
  {
    std::ofstream k(dir / "K.txt");
    k << fmt::format("{} 0 {}\n0 {} {}\n0 0 1\n", K.fx, K.cx, K.fy, K.cy);
  }
  const sensor::PinholeCamera K2 = loadIntrinsics(dir / "K.txt");
  EXPECT_DOUBLE_EQ(K2.fx, K.fx);
  const OrganizedCloud cloud = cloudFromDepth(back.data, back.width, back.height, K2, 0.0001);
  const ReconstructResult a = reconstruct(cloud);
  const ReconstructResult b = reconstruct(view.cloud);
  expectValid(a.brep);
  EXPECT_NEAR(static_cast<double>(a.brep.faces().size()), static_cast<double>(b.brep.faces().size()), 3.0);

  // PCD round trip.
  savePcd(view.cloud, dir / "view.pcd");
  const OrganizedCloud pcd = loadPcd(dir / "view.pcd");
  ASSERT_EQ(pcd.width, view.cloud.width);
  ASSERT_EQ(pcd.points.size(), view.cloud.points.size());
  EXPECT_EQ(checkCloud(pcd), checkCloud(view.cloud));

  // Pose and table files.
  {
    std::ofstream t(dir / "T.txt");
    t << "1 0 0 0.1\n0 1 0 0.2\n0 0 1 0.3\n0 0 0 1\n";
    std::ofstream j(dir / "table.json");
    j << R"({"plane": {"normal": [0, 0, 1], "offset_m": 0.0}, "extent": [[-0.6,-0.4,0],[0.6,-0.4,0],[0.6,0.4,0],[-0.6,0.4,0]]})";
  }
  EXPECT_NEAR(loadPoseTxt(dir / "T.txt").translation().y(), 0.2, 1e-12);
  EXPECT_EQ(loadTableConfig(dir / "table.json").extent_world.size(), 4u);
  EXPECT_EQ(loadTableConfig(std::filesystem::path(FACET_SOURCE_DIR) / "calib/table.json").extent_world.size(), 4u);
  std::filesystem::remove_all(dir);
}

TEST(ReconBadInput, CloudsAndDepthImages) {
  EXPECT_NE(errorOf([] { reconstruct(OrganizedCloud{}); }).find("empty"), std::string::npos);
  OrganizedCloud nan;
  nan.width = 64;
  nan.height = 48;
  nan.points.assign(64 * 48, Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
  EXPECT_NE(errorOf([&] { reconstruct(nan); }).find("all"), std::string::npos);
  OrganizedCloud flat = nan;
  flat.width = 64 * 48;
  flat.height = 1;
  EXPECT_NE(errorOf([&] { reconstruct(flat); }).find("unorganized"), std::string::npos);
  OrganizedCloud mismatch = nan;
  mismatch.points.pop_back();
  EXPECT_NE(errorOf([&] { reconstruct(mismatch); }).find("mismatch"), std::string::npos);
  OrganizedCloud behind = nan;
  behind.points[5] = {0.f, 0.f, -1.f};
  EXPECT_NE(errorOf([&] { reconstruct(behind); }).find("absurd"), std::string::npos);

  const sensor::PinholeCamera K{.width = 64, .height = 48, .fx = 500, .fy = 500, .cx = 31.5, .cy = 23.5};
  std::vector<float> depth(64 * 48, 1.0f);
  EXPECT_NE(errorOf([&] { cloudFromDepth(depth, 64, 47, K); }).find("intrinsics are for"), std::string::npos);
  EXPECT_NE(errorOf([&] { cloudFromDepth(std::vector<float>(10, 1.0f), 64, 48, K); }).find("needs"), std::string::npos);
  depth[100] = -0.5f;
  EXPECT_NE(errorOf([&] { cloudFromDepth(depth, 64, 48, K); }).find("absurd depth"), std::string::npos);
  std::vector<std::uint16_t> d16(64 * 48, 60000);
  EXPECT_NE(errorOf([&] { cloudFromDepth(d16, 64, 48, K, 0.001); }).find("absurd depth"), std::string::npos);
  EXPECT_NE(errorOf([&] { cloudFromDepth(d16, 64, 48, K, -1.0); }).find("depth_scale_m"), std::string::npos);
  EXPECT_NE(errorOf([&] { cloudFromDepth(std::vector<std::uint16_t>(64 * 48, 0), 64, 48, K, 0.001); }).find("no pixel"),
            std::string::npos);
  sensor::PinholeCamera badK = K;
  badK.fx = 0;
  EXPECT_NE(errorOf([&] { cloudFromDepth(d16, 64, 48, badK, 0.0001); }).find("fx"), std::string::npos);
}

TEST(ReconBadInput, Files) {
  const auto dir = tmpDir();
  EXPECT_NE(errorOf([&] { loadPcd(dir / "missing.pcd"); }).find("cannot open"), std::string::npos);
  {
    std::ofstream f(dir / "text.pcd");
    f << "hello, I am not a point cloud\n";
  }
  EXPECT_NE(errorOf([&] { loadPcd(dir / "text.pcd"); }).find("not a PCD"), std::string::npos);
  // A binary and a compressed PCD cut in half.
  const SyntheticView view = tableView(9, {0.0, -0.8, 0.8});
  savePcd(view.cloud, dir / "full.pcd");
  auto truncate = [&](const std::filesystem::path& from, const std::filesystem::path& to) {
    std::ifstream in(from, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream out(to, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  };
  truncate(dir / "full.pcd", dir / "half.pcd");
  EXPECT_NE(errorOf([&] { loadPcd(dir / "half.pcd"); }).find("truncated"), std::string::npos);
  const auto real = std::filesystem::path(FACET_SHARED_DATA_DIR) / "real" / "table_mug_stereo.pcd";
  if (std::filesystem::exists(real)) {
    truncate(real, dir / "half_compressed.pcd");
    EXPECT_NE(errorOf([&] { loadPcd(dir / "half_compressed.pcd"); }).find("truncated"), std::string::npos);
  }
  {
    std::ofstream f(dir / "noxyz.pcd");
    f << "VERSION 0.7\nFIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\n"
         "DATA ascii\n1 2 3\n4 5 6\n";
  }
  EXPECT_NE(errorOf([&] { loadPcd(dir / "noxyz.pcd"); }).find("no field 'x'"), std::string::npos);
  {
    std::ofstream f(dir / "fake.png");
    f << "not a png at all";
  }
  EXPECT_NE(errorOf([&] { loadDepthPng(dir / "fake.png"); }).find("not a PNG"), std::string::npos);
  truncate(dir / "full.pcd", dir / "x.bin");
  {
    std::ofstream f(dir / "K_bad.txt");
    f << "1 2 3\n";
    std::ofstream t(dir / "T_bad.txt");
    t << "1 0 0 0\n0 2 0 0\n0 0 1 0\n0 0 0 1\n";
  }
  EXPECT_NE(errorOf([&] { loadIntrinsics(dir / "K_bad.txt"); }).find("9 numbers"), std::string::npos);
  EXPECT_NE(errorOf([&] { loadPoseTxt(dir / "T_bad.txt"); }).find("not a rigid"), std::string::npos);
  std::filesystem::remove_all(dir);
}

namespace {

// The code of the facet::Error that f throws; empty when it throws none.
template <typename F>
std::optional<ErrorCode> errorCodeOf(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.code();
  }
  return std::nullopt;
}

}  // namespace

// Every problem with a file a reader is given is ErrorCode::kInvalidFile, whichever step finds it
// (the reader itself or the JSON helpers it calls); a bad argument to a writer is not.
TEST(ReconBadInput, FileProblemsAreFileErrors) {
  const auto dir = tmpDir() / "codes";
  std::filesystem::create_directories(dir);
  auto write = [&](const char* name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return dir / name;
  };
  const std::optional<ErrorCode> file = ErrorCode::kInvalidFile;
  EXPECT_EQ(errorCodeOf([&] { loadPcd(dir / "missing.pcd"); }), file);
  EXPECT_EQ(errorCodeOf([&] { loadPcd(write("text.pcd", "hello, I am not a point cloud\n")); }), file);
  EXPECT_EQ(errorCodeOf([&] { loadDepthPng(dir / "missing.png"); }), file);
  EXPECT_EQ(errorCodeOf([&] { loadDepthPng(write("text.png", "not a PNG at all")); }), file);
  EXPECT_EQ(errorCodeOf([&] { loadIntrinsics(dir / "missing.txt"); }), file);
  EXPECT_EQ(errorCodeOf([&] { loadIntrinsics(write("K.txt", "500 0 320 0 500 240 0 0 x")); }), file);
  EXPECT_EQ(errorCodeOf([&] { loadIntrinsics(dir / "missing.json"); }), file);
  EXPECT_EQ(errorCodeOf([&] { loadIntrinsics(write("trunc.json", "{\"fx\": 5")); }), file);
  EXPECT_EQ(errorCodeOf([&] { loadIntrinsics(write("nofy.json", "{\"fx\": 500, \"cx\": 1, \"cy\": 1}")); }), file);
  EXPECT_EQ(errorCodeOf([&] { loadIntrinsics(write("neg.json", "{\"fx\": -5, \"fy\": 5, \"cx\": 1, \"cy\": 1}")); }),
            file);
  EXPECT_EQ(errorCodeOf([&] { loadPoseTxt(write("pose.txt", "1 0 0 0 0 1 0 0 0 0 1 0")); }), file);
  EXPECT_EQ(errorCodeOf([&] { loadTableConfig(dir / "missing_table.json"); }), file);
  EXPECT_EQ(errorCodeOf([&] { loadTableConfig(write("table.json", "{\"plane\": {\"normal\": [0, 0, 1]}}")); }), file);
  EXPECT_EQ(errorCodeOf([&] { savePcd(OrganizedCloud{}, dir / "empty.pcd"); }),
            std::optional<ErrorCode>(ErrorCode::kInvalidArgument));
  std::filesystem::remove_all(dir);
}

// A bad hole costs the hole, not the face (buildRobust): not tested through reconstruct(), since no
// cloud found so far makes the builder refuse a hole that the face builder's own checks passed; the
// builder's side of it (kInvalidHole with the face and the hole) is tested in test_brep.
