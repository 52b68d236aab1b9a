// Recognition speed and quality: facet's B-Rep recogniser against PCL's point-pair-feature (PPF)
// recogniser, on the same simulated N10 views of the same 25 polyhedral database models, one thread.
//
// Scenes (built once, before any row runs): `single` = each of the 25 models alone on the table, one
// view each; `clutter5` / `clutter8` = 5 / 8 random models (sim::randomObjects), a few seeds, views
// around the table. Each row runs exactly one iteration per view of its scene (a repetition sees every
// view once), so the time column is the mean time per view and the rows of one scene are comparable.
// - recog/facet/<scene>: recog::Recognizer::recognize(view B-Rep in the world frame, table plane z = 0,
//   the view's measured depth and camera pose as ViewEvidence without φ(C): the depth says where the
//   view lost a face to an occluding object, as the tracker's call has it).
//   The reconstruction is the input and is not timed; the Recognizer (its index) is built once,
//   outside the loop: its construction time is the row recog/facet_index/db25 and the counter index_ms.
// - recog/pcl_ppf/<scene>: per model, a cloud sampled from the model B-Rep's faces (3 mm grid, face
//   normals), VoxelGrid to 5 % of its diameter (≥ 1 cm, see below), PPFEstimation → PPFHashMapSearch,
//   all built once outside the loop (counter index_ms). Timed per view: the capture's organized cloud
//   to the world frame, table points removed (z ≤ 5 mm), VoxelGrid 5 mm, NormalEstimation (1 cm radius,
//   oriented to the camera), VoxelGrid to each model's leaf, then per model PPFRegistration → its best
//   pose, refined by point-to-plane ICP on the model points facing the camera, kept when ≥ 30 % of
//   those points lie within 5 mm of a scene point (5 mm clouds); then one model per scene region:
//   by inlier count, each kept unless more than half of its inlier scene points went to a better one.
//   Its time excludes the scene's preparation (counter prepare_ms), as facet's excludes the
//   reconstruction: both rows start from what the recogniser reads. Rows: single3 and clutter5.
// Counters: recall over the placements with ≥ 30 % of their non-bottom area measured (`visible`; the
// area is summed from capture.truth, each pixel's footprint on its face); precision over all
// hypotheses; a hypothesis is right when it names a present model and its pose error
// (recog::poseError modulo the model's symmetry group) is ≤ 5 mm and ≤ 3°, one right hypothesis per
// placement. t_mm / r_deg: mean error of the right ones; t_mm_med / r_deg_med: median error of every
// hypothesis that names a present model (how far off the poses are, right or not). hyps: hypotheses per
// view. Run with --benchmark_format=json.
#include <benchmark/benchmark.h>

#include <fmt/format.h>

#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cmath>
#include <map>
#include <memory>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <pcl/common/common.h>
#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/features/normal_3d.h>
#include <pcl/features/ppf.h>
#include <pcl/filters/filter.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/ppf_registration.h>
#include <pcl/search/kdtree.h>

#include "facet/brep/database.hpp"
#include "facet/recog/recognizer.hpp"
#include "facet/sim/objects.hpp"
#include "facet/sim/recog_scene.hpp"
#include "facet/sim/scene.hpp"
#include "facet/sim/sensor.hpp"

namespace {

namespace brep = facet::brep;
namespace recog = facet::recog;
namespace sim = facet::sim;
using Clock = std::chrono::steady_clock;
using PointN = pcl::PointNormal;
using CloudN = pcl::PointCloud<PointN>;

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// Scoring, the same for both rows.
constexpr double kRightTranslationM = 0.005;
constexpr double kRightRotationRad = 3.0 * std::numbers::pi / 180.0;
constexpr double kVisibleShare = 0.3;

// PCL PPF settings, scaled to table-top objects of 4-20 cm. PPF clouds are voxels of 5 % of the
// model's diameter (Drost et al.'s relative sampling), at least 1 cm, with the same distance step;
// the scene is voxelized at each model's leaf. Not finer, because PCL 1.13's PPFHashMapSearch hashes
// its keys with h1 ^ (h2 << 1) ^ (h3 << 2) ^ (h4 << 3) of small integers: nearly every key collides,
// and building and querying the map grows with the square of the pair count (at 1 cm the 18 cm panel,
// 983 points, took 68 s to index; at 5 mm the 6 cm cube, 829 points, 36 s; PCL issue #6217, fixed in
// PCL 1.15 by #6223). ICP and the inlier test use 5 mm clouds.
constexpr float kModelGridM = 0.003f;
constexpr float kLeafM = 0.005f;  // scene for normals, ICP and verification
constexpr float kPpfLeafMinM = 0.01f;
constexpr float kPpfRelativeLeaf = 0.05f;  // of the model diameter
constexpr float kTableCutM = 0.005f;
constexpr double kNormalRadiusM = 0.01;
constexpr float kPpfAngleStepRad = 12.0f * std::numbers::pi_v<float> / 180.0f;
constexpr unsigned kSceneRefRate = 5;
constexpr float kClusterPositionM = 0.01f;
constexpr float kClusterRotationRad = 12.0f * std::numbers::pi_v<float> / 180.0f;
constexpr double kIcpMaxCorrespondenceM = 0.01;
constexpr int kIcpIterations = 20;
constexpr float kInlierM = 0.005f;
constexpr double kAcceptShare = 0.3;

struct Placement {
  std::string model;
  Eigen::Isometry3d T_world_object;
  double visible_share = 0.0;  // measured share of the non-bottom area
};

struct View {
  sim::SceneView sv;
  std::vector<Placement> truth;
  std::vector<float> depth;  // the capture's camera z per pixel, NaN where nothing was measured
};

struct Scene {
  std::string name;
  std::vector<View> views;
};

struct Hyp {
  std::string model;
  Eigen::Isometry3d T_world_model;
};

struct PpfModel {
  std::string name;
  CloudN::Ptr cloud;          // voxels of `leaf`: what PPF matches
  CloudN::Ptr fine;           // kLeafM voxels: what ICP and the inlier test use
  float leaf = kPpfLeafMinM;  // of `cloud`, and the PPF distance step
  pcl::PPFHashMapSearch::Ptr search;
};

// VoxelGrid of a cloud with normals; the normals averaged in a voxel are made unit length again.
CloudN::Ptr voxels(const CloudN::ConstPtr& in, float leaf) {
  auto out = std::make_shared<CloudN>();
  pcl::VoxelGrid<PointN> vg;
  vg.setLeafSize(leaf, leaf, leaf);
  vg.setInputCloud(in);
  vg.filter(*out);
  for (auto& p : out->points) p.getNormalVector3fMap().normalize();
  return out;
}

struct Bench {
  brep::ObjectDatabase db;  // the 25 polyhedral models
  std::unique_ptr<recog::Recognizer> recognizer;
  double index_ms = 0.0;
  std::vector<PpfModel> ppf;
  double ppf_index_ms = 0.0;
  std::vector<Scene> scenes;
};
Bench* g = nullptr;

// Measured share of each placement's non-bottom area: per truth pixel, the footprint of the pixel
// on its face plane, z² / (fx fy |n·d|) for the ray d = ((u - cx)/fx, (v - cy)/fy, 1).
std::vector<Placement> truthOf(const sim::SceneState& state, const sim::SceneView& sv) {
  const sim::TruthScene truth = sim::buildTruth(state, g->db);
  const auto& cam = *sv.capture.cloud.intrinsics;
  const Eigen::Isometry3d T_cam_world = sv.T_world_cam.inverse();
  std::vector<Placement> out;
  std::vector<double> seen(truth.objects.size(), 0.0);
  for (const auto& p : truth.objects) out.push_back({p.model, p.T_world_object, 0.0});
  const int w = sv.capture.cloud.width;
  for (std::size_t i = 0; i < sv.capture.truth.size(); ++i) {
    const brep::FaceId id = sv.capture.truth[i];
    if (id == brep::kNoFace || id < 1000 || id >= 900000) continue;
    const std::size_t k = id / 1000 - 1;
    const brep::Face& f = truth.objects[k].faces_world.face(id % 1000);
    const Eigen::Vector3d n = T_cam_world.linear() * f.plane.normal;
    const double offset = f.plane.offset_m - f.plane.normal.dot(sv.T_world_cam.translation());
    const double u = static_cast<double>(static_cast<int>(i) % w), v = static_cast<double>(static_cast<int>(i) / w);
    const Eigen::Vector3d d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
    const double nd = std::abs(n.dot(d));
    if (nd < 1e-6) continue;
    const double z = offset / n.dot(d);
    seen[k] += z * z / (cam.fx * cam.fy * nd);
  }
  for (std::size_t k = 0; k < out.size(); ++k) {
    double area = 0.0;
    for (const auto& f : truth.objects[k].faces_world.faces()) area += f.area_m2;
    out[k].visible_share = seen[k] / area;
  }
  return out;
}

struct Tally {
  std::size_t views = 0, hyps = 0, right = 0, visible = 0, found = 0;
  double t_sum = 0.0, r_sum = 0.0;
  std::vector<double> t_model, r_model;

  static inline std::set<const View*> explained_once;

  void add(const View& v, const std::vector<Hyp>& hs) {
    if (std::getenv("BENCH_RECOG_VERBOSE") && explained_once.insert(&v).second) explain(v, hs);
    ++views;
    hyps += hs.size();
    std::vector<bool> claimed(v.truth.size(), false);
    for (const Hyp& h : hs) {
      for (std::size_t k = 0; k < v.truth.size(); ++k) {
        if (v.truth[k].model != h.model) continue;
        const auto e = recog::poseError(h.T_world_model, v.truth[k].T_world_object, g->recognizer->symmetries(h.model),
                                        g->recognizer->referencePoint(h.model));
        t_model.push_back(e.translation_m * 1e3);
        r_model.push_back(e.rotation_rad * 180.0 / std::numbers::pi);
        if (!claimed[k] && e.translation_m <= kRightTranslationM && e.rotation_rad <= kRightRotationRad) {
          claimed[k] = true;
          ++right;
          t_sum += e.translation_m * 1e3;
          r_sum += e.rotation_rad * 180.0 / std::numbers::pi;
        }
        break;  // models are distinct within a scene
      }
    }
    for (std::size_t k = 0; k < v.truth.size(); ++k) {
      if (v.truth[k].visible_share < kVisibleShare) continue;
      ++visible;
      if (claimed[k]) ++found;
    }
  }

  // Per view, for BENCH_RECOG_VERBOSE: each placement with its measured share and each hypothesis
  // with its error against the placement of its model.
  static void explain(const View& v, const std::vector<Hyp>& hs) {
    fmt::print(stderr, "view:");
    for (const auto& p : v.truth) fmt::print(stderr, " {}({:.0f}%)", p.model, 100.0 * p.visible_share);
    fmt::print(stderr, "\n");
    for (const Hyp& h : hs) {
      std::string what = "absent";
      for (const auto& p : v.truth) {
        if (p.model != h.model) continue;
        const auto e = recog::poseError(h.T_world_model, p.T_world_object, g->recognizer->symmetries(h.model),
                                        g->recognizer->referencePoint(h.model));
        what = fmt::format("{:.1f} mm {:.1f} deg", 1e3 * e.translation_m, e.rotation_rad * 180.0 / std::numbers::pi);
      }
      fmt::print(stderr, "  hyp {}: {}\n", h.model, what);
    }
  }

  static double median(std::vector<double> x) {
    if (x.empty()) return std::nan("");
    std::nth_element(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(x.size() / 2), x.end());
    return x[x.size() / 2];
  }

  void report(benchmark::State& state) const {
    const auto d = [](std::size_t a, std::size_t b) {
      return b == 0 ? std::nan("") : static_cast<double>(a) / static_cast<double>(b);
    };
    state.counters["recall"] = d(found, visible);
    state.counters["precision"] = d(right, hyps);
    state.counters["t_mm"] = right == 0 ? std::nan("") : t_sum / static_cast<double>(right);
    state.counters["r_deg"] = right == 0 ? std::nan("") : r_sum / static_cast<double>(right);
    state.counters["t_mm_med"] = median(t_model);
    state.counters["r_deg_med"] = median(r_model);
    state.counters["hyps"] = d(hyps, views);
    state.counters["visible"] = d(visible, views);
  }
};

// ---------------------------------------------------------------------------------------------- facet

void benchFacetIndex(benchmark::State& state) {
  for (auto _ : state) {
    recog::Recognizer r(g->db);
    benchmark::DoNotOptimize(&r);
  }
}

void benchFacet(benchmark::State& state, const Scene* scene) {
  const brep::Plane table{Eigen::Vector3d::UnitZ(), 0.0};
  std::vector<std::vector<Hyp>> results;
  std::size_t k = 0;
  for (auto _ : state) {
    const View& v = scene->views[k++ % scene->views.size()];
    const recog::ViewEvidence evidence{nullptr, *v.sv.capture.cloud.intrinsics, v.sv.T_world_cam, v.depth};
    const auto recognitions = g->recognizer->recognize(v.sv.reconstruction.brep, table, &evidence);
    std::vector<Hyp> hs;
    for (const auto& r : recognitions) hs.push_back({r.hypothesis.model, r.hypothesis.T_world_model});
    results.push_back(std::move(hs));
  }
  Tally tally;
  for (std::size_t i = 0; i < results.size(); ++i) tally.add(scene->views[i % scene->views.size()], results[i]);
  tally.report(state);
  state.counters["index_ms"] = g->index_ms;
}

// -------------------------------------------------------------------------------------------- PCL PPF

bool insidePolygon(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    if ((poly[i].y() > p.y()) != (poly[j].y() > p.y()) &&
        p.x() < (poly[j].x() - poly[i].x()) * (p.y() - poly[i].y()) / (poly[j].y() - poly[i].y()) + poly[i].x())
      in = !in;
  }
  return in;
}

// Points on a grid of `step` over every face (holes left out), with the face's outward normal. Each
// point is jittered in its plane by up to a tenth of the step: on an exact grid, points on opposite
// faces line up with the normal, a pair PPF cannot describe (PCL logs an error for every such pair).
CloudN::Ptr sampleSurface(const brep::BRep& model, double step) {
  auto cloud = std::make_shared<CloudN>();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.1 * step, 0.1 * step);
  for (const brep::Face& f : model.faces()) {
    const Eigen::Vector3d n = f.plane.normal;
    const Eigen::Vector3d a = n.unitOrthogonal(), b = n.cross(a);
    const Eigen::Vector3d origin = f.plane.offset_m * n;
    const auto to2d = [&](const std::vector<Eigen::Vector3d>& loop) {
      std::vector<Eigen::Vector2d> out;
      for (const auto& p : loop) out.emplace_back(a.dot(p - origin), b.dot(p - origin));
      return out;
    };
    std::vector<std::vector<Eigen::Vector2d>> loops{to2d(model.loopPoints(f.outer))};
    for (const brep::Index h : f.holes) loops.push_back(to2d(model.loopPoints(h)));
    Eigen::Vector2d lo = loops[0][0], hi = loops[0][0];
    for (const auto& p : loops[0]) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    for (double x = lo.x() + 0.5 * step; x < hi.x(); x += step) {
      for (double y = lo.y() + 0.5 * step; y < hi.y(); y += step) {
        const Eigen::Vector2d q(x, y);
        bool in = false;
        for (const auto& loop : loops) in ^= insidePolygon(loop, q);  // even-odd: holes cut out
        if (!in) continue;
        const Eigen::Vector3d p = origin + (x + jitter(rng)) * a + (y + jitter(rng)) * b;
        PointN pt;
        pt.x = static_cast<float>(p.x()), pt.y = static_cast<float>(p.y()), pt.z = static_cast<float>(p.z());
        pt.normal_x = static_cast<float>(n.x()), pt.normal_y = static_cast<float>(n.y()),
        pt.normal_z = static_cast<float>(n.z());
        cloud->push_back(pt);
      }
    }
  }
  return cloud;
}

PpfModel buildPpfModel(const brep::ObjectModel& m) {
  const CloudN::Ptr dense = sampleSurface(m.brep, kModelGridM);
  Eigen::Vector4f lo, hi;
  pcl::getMinMax3D(*dense, lo, hi);
  const float leaf = std::max(kPpfLeafMinM, kPpfRelativeLeaf * (hi - lo).head<3>().norm());
  const CloudN::Ptr cloud = voxels(dense, leaf);
  auto features = std::make_shared<pcl::PointCloud<pcl::PPFSignature>>();
  pcl::PPFEstimation<PointN, PointN, pcl::PPFSignature> est;
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  est.compute(*features);
  auto search = std::make_shared<pcl::PPFHashMapSearch>(kPpfAngleStepRad, leaf);
  search->setInputFeatureCloud(features);
  return {m.name, cloud, voxels(dense, kLeafM), leaf, search};
}

struct PpfTimes {
  double prepare_ms = 0.0, ppf_ms = 0.0, icp_ms = 0.0, verify_ms = 0.0;
};

struct Scored {
  Hyp hyp;
  pcl::Indices scene_points;  // scene points within kInlierM of its seen model points
  double score = 0.0;         // inliers less outliers (seen model points with no scene point near)
};

// One model per scene region, as a PPF pipeline uses it: the hypotheses by score (inliers less
// outliers: by inliers alone the largest model wins every region), each accepted unless more than
// half of its inlier scene points went to one accepted before.
std::vector<Hyp> onePerRegion(std::vector<Scored> scored, std::size_t scene_size) {
  std::sort(scored.begin(), scored.end(), [](const Scored& a, const Scored& b) { return a.score > b.score; });
  std::vector<char> claimed(scene_size, 0);
  std::vector<Hyp> out;
  for (Scored& h : scored) {
    std::sort(h.scene_points.begin(), h.scene_points.end());
    h.scene_points.erase(std::unique(h.scene_points.begin(), h.scene_points.end()), h.scene_points.end());
    std::size_t taken = 0;
    for (const auto i : h.scene_points) taken += claimed[static_cast<std::size_t>(i)] ? 1 : 0;
    if (2 * taken > h.scene_points.size()) continue;
    for (const auto i : h.scene_points) claimed[static_cast<std::size_t>(i)] = 1;
    out.push_back(std::move(h.hyp));
  }
  return out;
}

std::vector<Hyp> ppfRecognize(const View& v, PpfTimes& times, std::size_t& scene_points) {
  auto t0 = Clock::now();
  // The scene: world frame, table removed, 5 mm voxels, normals facing the camera.
  auto xyz = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  const Eigen::Isometry3f T = v.sv.T_world_cam.cast<float>();
  for (const auto& p_cam : v.sv.capture.cloud.points) {
    if (!p_cam.allFinite()) continue;
    const Eigen::Vector3f p = T * p_cam;
    if (p.z() > kTableCutM) xyz->push_back({p.x(), p.y(), p.z()});
  }
  auto down = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setLeafSize(kLeafM, kLeafM, kLeafM);
  vg.setInputCloud(xyz);
  vg.filter(*down);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(down);
  ne.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  ne.setRadiusSearch(kNormalRadiusM);
  const Eigen::Vector3f eye = T.translation();
  ne.setViewPoint(eye.x(), eye.y(), eye.z());
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);
  auto with_nan = std::make_shared<CloudN>();
  pcl::concatenateFields(*down, normals, *with_nan);
  auto scene = std::make_shared<CloudN>();
  pcl::Indices kept;
  pcl::removeNaNNormalsFromPointCloud(*with_nan, *scene, kept);
  std::map<float, CloudN::Ptr> coarse;  // the scene at each model's PPF leaf
  for (const PpfModel& m : g->ppf)
    if (!coarse.count(m.leaf)) coarse[m.leaf] = voxels(scene, m.leaf);
  scene_points = scene->size();
  pcl::KdTreeFLANN<PointN> scene_tree;
  scene_tree.setInputCloud(scene);
  times.prepare_ms += msSince(t0);

  std::vector<Scored> scored;
  if (scene->size() < 10) return {};
  pcl::Indices nn(1);
  std::vector<float> nn_d2(1);
  for (const PpfModel& m : g->ppf) {
    t0 = Clock::now();
    pcl::PPFRegistration<PointN, PointN> reg;
    reg.setSceneReferencePointSamplingRate(kSceneRefRate);
    reg.setPositionClusteringThreshold(kClusterPositionM);
    reg.setRotationClusteringThreshold(kClusterRotationRad);
    reg.setSearchMethod(m.search);
    reg.setInputSource(m.cloud);
    reg.setInputTarget(coarse.at(m.leaf));
    CloudN aligned;
    reg.align(aligned);
    Eigen::Matrix4f T_world_model = reg.getFinalTransformation();
    times.ppf_ms += msSince(t0);

    // The model points the camera would see at that pose (facing it, not the bottom).
    t0 = Clock::now();
    const auto facing = [&](const Eigen::Matrix4f& M) {
      auto front = std::make_shared<CloudN>();
      const Eigen::Matrix3f R = M.topLeftCorner<3, 3>();
      const Eigen::Vector3f t = M.topRightCorner<3, 1>();
      for (const PointN& p : m.fine->points) {
        if (p.z < 0.001f && p.normal_z < -0.9f) continue;
        const Eigen::Vector3f q = R * p.getVector3fMap() + t;
        if ((R * p.getNormalVector3fMap()).dot(eye - q) > 0.0f) front->push_back(p);
      }
      return front;
    };
    const CloudN::Ptr front = facing(T_world_model);
    if (front->size() >= 10) {
      pcl::IterativeClosestPointWithNormals<PointN, PointN> icp;
      icp.setMaxCorrespondenceDistance(kIcpMaxCorrespondenceM);
      icp.setMaximumIterations(kIcpIterations);
      icp.setInputSource(front);
      icp.setInputTarget(scene);
      CloudN refined;
      icp.align(refined, T_world_model);
      if (icp.hasConverged()) T_world_model = icp.getFinalTransformation();
    }
    times.icp_ms += msSince(t0);

    t0 = Clock::now();
    const CloudN::Ptr seen = facing(T_world_model);
    Scored h{{m.name, Eigen::Isometry3d(T_world_model.cast<double>())}, {}};
    for (const PointN& p : seen->points) {
      PointN q;
      q.getVector3fMap() =
          T_world_model.topLeftCorner<3, 3>() * p.getVector3fMap() + T_world_model.topRightCorner<3, 1>();
      if (scene_tree.nearestKSearch(q, 1, nn, nn_d2) == 1 && nn_d2[0] <= kInlierM * kInlierM)
        h.scene_points.push_back(nn[0]);
    }
    times.verify_ms += msSince(t0);
    const auto inliers = static_cast<double>(h.scene_points.size()), all = static_cast<double>(seen->size());
    h.score = inliers - (all - inliers);
    if (!seen->empty() && inliers >= kAcceptShare * all) scored.push_back(std::move(h));
  }
  t0 = Clock::now();
  std::vector<Hyp> out = onePerRegion(std::move(scored), scene->size());
  times.verify_ms += msSince(t0);
  return out;
}

// The PPF hash maps, built once on first use (minutes with Debian's PCL 1.13: see the file's top).
void indexPpf() {
  if (!g->ppf.empty()) return;
  const auto t0 = Clock::now();
  for (const auto& m : g->db) {
    const auto t1 = Clock::now();
    g->ppf.push_back(buildPpfModel(m));
    if (std::getenv("BENCH_RECOG_VERBOSE"))
      fmt::print(stderr, "  PPF model {}: {} points at {:.1f} mm, {:.0f} ms\n", m.name, g->ppf.back().cloud->size(),
                 1e3 * g->ppf.back().leaf, msSince(t1));
  }
  g->ppf_index_ms = msSince(t0);
  fmt::print(stderr, "bench_recog: indexed {} models in {:.0f} ms (PPF)\n", g->db.size(), g->ppf_index_ms);
}

void benchPpf(benchmark::State& state, const Scene* scene) {
  indexPpf();
  std::vector<std::vector<Hyp>> results;
  PpfTimes times;
  std::size_t k = 0, points = 0, p = 0;
  for (auto _ : state) {
    const double prepared_ms = times.prepare_ms;
    const auto t0 = Clock::now();
    results.push_back(ppfRecognize(scene->views[k++ % scene->views.size()], times, p));
    // As facet's row starts from the view's B-Rep, this one starts from the prepared scene cloud.
    state.SetIterationTime((msSince(t0) - (times.prepare_ms - prepared_ms)) / 1e3);
    points += p;
  }
  Tally tally;
  for (std::size_t i = 0; i < results.size(); ++i) tally.add(scene->views[i % scene->views.size()], results[i]);
  tally.report(state);
  const double n = static_cast<double>(results.size());
  state.counters["prepare_ms"] = times.prepare_ms / n;
  state.counters["ppf_ms"] = times.ppf_ms / n;
  state.counters["icp_ms"] = times.icp_ms / n;
  state.counters["verify_ms"] = times.verify_ms / n;
  state.counters["scene_pts"] = static_cast<double>(points) / n;
  state.counters["index_ms"] = g->ppf_index_ms;
}

// ------------------------------------------------------------------------------------------- scenes

View makeView(const sim::SceneState& state, sim::SimulatedN10& sensor, const Eigen::Isometry3d& T_world_cam,
              std::uint64_t seed) {
  View v{sim::captureView(state, g->db, sensor, T_world_cam, seed), {}, {}};
  v.truth = truthOf(state, v.sv);
  v.depth.reserve(v.sv.capture.cloud.points.size());
  for (const auto& p : v.sv.capture.cloud.points) v.depth.push_back(p.allFinite() ? p.z() : std::nanf(""));
  return v;
}

std::vector<Scene> makeScenes(sim::SimulatedN10& sensor) {
  std::vector<Scene> scenes;
  Scene single{"single", {}};
  for (std::size_t i = 0; i < g->db.size(); ++i) {
    sim::SceneState state;
    const std::string& model = g->db[i].name;
    const auto pose = sim::freePose(state, g->db, model, 100 + i);
    if (!pose) throw std::runtime_error("bench_recog: no free pose for " + model);
    state.objects.push_back({"o0", model, *pose, 0});
    const double azimuth = -0.5 * std::numbers::pi + 2.0 * std::numbers::pi * static_cast<double>(i) / 25.0;
    const auto T = sim::viewsAround(1, azimuth, 0.9, 0.6, {pose->x_m, pose->y_m, 0.03})[0];
    single.views.push_back(makeView(state, sensor, T, 1000 + i));
  }
  Scene single3{"single3", {single.views.begin(), single.views.begin() + 3}};
  scenes.push_back(std::move(single));
  for (const int count : {5, 8}) {
    Scene s{fmt::format("clutter{}", count), {}};
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      sim::SceneState state;
      state.objects = sim::randomObjects(g->db, count, seed);
      const auto poses = sim::viewsAround(2, -0.5 * std::numbers::pi + 0.4 * static_cast<double>(seed));
      for (std::size_t k = 0; k < poses.size(); ++k)
        s.views.push_back(makeView(state, sensor, poses[k], 10 * seed + k));
    }
    scenes.push_back(std::move(s));
  }
  scenes.push_back(std::move(single3));  // last: the peers' scene
  return scenes;
}

}  // namespace

int main(int argc, char** argv) {
  // As bench_recon: keep freed memory in the heap so per-call allocations do not pay page faults.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  // PCL logs every point pair whose features cannot be computed (normal along the pair's line); on
  // planar objects there are thousands per call and the logging would dominate PCL's time.
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  static Bench bench;
  g = &bench;
  for (const auto& m : sim::builtinObjects())
    if (!m.curved) bench.db.add(m);

  auto t0 = Clock::now();
  bench.recognizer = std::make_unique<recog::Recognizer>(bench.db);
  bench.index_ms = msSince(t0);
  fmt::print(stderr, "bench_recog: indexed {} models in {:.0f} ms (facet)\n", bench.db.size(), bench.index_ms);

  t0 = Clock::now();
  sim::SimulatedN10 sensor(sim::nominalSimSensor(), {.backend = facet::gpu::Backend::kCpu});
  bench.scenes = makeScenes(sensor);
  fmt::print(stderr, "bench_recog: scenes captured and reconstructed in {:.1f} s\n", msSince(t0) / 1e3);
  for (const Scene& s : bench.scenes) {
    std::size_t visible = 0, placements = 0;
    for (const View& v : s.views) {
      placements += v.truth.size();
      for (const auto& p : v.truth) visible += p.visible_share >= kVisibleShare ? 1 : 0;
    }
    fmt::print(stderr, "  {}: {} views, {} placements, {} visible (>= {:.0f} % of their area measured)\n", s.name,
               s.views.size(), placements, visible, 100.0 * kVisibleShare);
  }

  benchmark::RegisterBenchmark("recog/facet_index/db25", benchFacetIndex)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime()
      ->Repetitions(3);
  // facet on every scene; both peers side by side on `single3` (the first 3 views of `single`),
  // where PCL's PPF finishes in minutes rather than hours (one repetition: a view takes minutes).
  for (const Scene& s : bench.scenes) {
    if (&s == &bench.scenes.back()) break;
    const auto views = static_cast<benchmark::IterationCount>(s.views.size());
    benchmark::RegisterBenchmark(("recog/facet/" + s.name).c_str(), benchFacet, &s)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime()
        ->Iterations(views)
        ->Repetitions(5);
  }
  const Scene& peers = bench.scenes.back();
  benchmark::RegisterBenchmark(("recog/facet/" + peers.name).c_str(), benchFacet, &peers)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime()
      ->Iterations(3)
      ->Repetitions(5);
  benchmark::RegisterBenchmark(("recog/pcl_ppf/" + peers.name).c_str(), benchPpf, &peers)
      ->Unit(benchmark::kMillisecond)
      ->UseManualTime()
      ->Iterations(3)
      ->Repetitions(1);
  // The peer on facet's clutter5 views (one repetition: minutes).
  const Scene& clutter5 = bench.scenes[1];
  benchmark::RegisterBenchmark("recog/pcl_ppf/clutter5", benchPpf, &clutter5)
      ->Unit(benchmark::kMillisecond)
      ->UseManualTime()
      ->Iterations(static_cast<benchmark::IterationCount>(clutter5.views.size()))
      ->Repetitions(1);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
