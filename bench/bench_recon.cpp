// Reconstruction speed: facet's grid segmentation + faces against PCL's
// IntegralImageNormalEstimation + OrganizedMultiPlaneSegmentation, same input, same run, one thread.
// Rows: recon/<facet|pcl>/<input>; medians over repetitions. Run with --benchmark_format=json.
// Inputs: a synthetic table view, the three real PCL clouds, and the 15 frames of the real APC shelf
// sequence (recon/<...>/apc_shelf/frame-NNNNNN; facet's rows carry `coverage`, the share of the
// pixels with depth that lie on a face).
#include <benchmark/benchmark.h>

#include <fmt/format.h>

#include <malloc.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include <pcl/features/integral_image_normal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/organized_multi_plane_segmentation.h>

#include "facet/brep/shapes.hpp"
#include "facet/recon/io.hpp"
#include "facet/recon/reconstruct.hpp"
#include "facet/sensor/camera.hpp"
#include "facet/recon/synthetic.hpp"

namespace {

using facet::recon::OrganizedCloud;

struct Input {
  std::string name;
  OrganizedCloud cloud;
  pcl::PointCloud<pcl::PointXYZ>::Ptr pcl_cloud;
};

pcl::PointCloud<pcl::PointXYZ>::Ptr toPcl(const OrganizedCloud& c) {
  auto out = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  out->width = static_cast<std::uint32_t>(c.width);
  out->height = static_cast<std::uint32_t>(c.height);
  out->is_dense = false;
  out->points.resize(c.points.size());
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    out->points[i].x = c.points[i].x();
    out->points[i].y = c.points[i].y();
    out->points[i].z = c.points[i].z();
  }
  return out;
}

using facet::sensor::lookAt;

void benchFacet(benchmark::State& state, const Input* in) {
  double seg = 0.0, faces = 0.0, coverage = 0.0;
  std::size_t n = 0, nfaces = 0;
  for (auto _ : state) {
    const facet::recon::ReconstructResult r = facet::recon::reconstruct(in->cloud);
    benchmark::DoNotOptimize(r.brep.faces().data());
    seg += r.segment_ms;
    faces += r.faces_ms;
    nfaces = r.brep.faces().size();
    coverage = r.coverage;
    ++n;
  }
  state.counters["segment_ms"] = seg / static_cast<double>(n);
  state.counters["faces_ms"] = faces / static_cast<double>(n);
  state.counters["faces"] = static_cast<double>(nfaces);
  // Share of the pixels with depth that lie on a face (the same every repetition).
  state.counters["coverage"] = coverage;
}

// PCL's organized pipeline in its fastest honest configuration: AVERAGE_3D_GRADIENT normals, then
// multi-plane segmentation with refinement (planes + boundaries, like ours), one thread.
void benchPcl(benchmark::State& state, const Input* in) {
  using Clock = std::chrono::steady_clock;
  std::size_t planes = 0, n = 0;
  double normals_ms = 0.0, segment_ms = 0.0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    pcl::IntegralImageNormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
    ne.setNormalEstimationMethod(ne.AVERAGE_3D_GRADIENT);
    ne.setMaxDepthChangeFactor(0.02f);
    ne.setNormalSmoothingSize(10.0f);
    ne.setInputCloud(in->pcl_cloud);
    auto normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
    ne.compute(*normals);
    const auto t1 = Clock::now();

    pcl::OrganizedMultiPlaneSegmentation<pcl::PointXYZ, pcl::Normal, pcl::Label> mps;
    mps.setMinInliers(300);
    mps.setAngularThreshold(0.017453 * 3.0);
    mps.setDistanceThreshold(0.02);
    mps.setInputNormals(normals);
    mps.setInputCloud(in->pcl_cloud);
    std::vector<pcl::PlanarRegion<pcl::PointXYZ>, Eigen::aligned_allocator<pcl::PlanarRegion<pcl::PointXYZ>>> regions;
    std::vector<pcl::ModelCoefficients> coefficients;
    std::vector<pcl::PointIndices> inliers;
    auto labels = std::make_shared<pcl::PointCloud<pcl::Label>>();
    std::vector<pcl::PointIndices> label_indices, boundary_indices;
    mps.segmentAndRefine(regions, coefficients, inliers, labels, label_indices, boundary_indices);
    benchmark::DoNotOptimize(regions.data());
    planes = regions.size();
    normals_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
    segment_ms += std::chrono::duration<double, std::milli>(Clock::now() - t1).count();
    ++n;
  }
  state.counters["faces"] = static_cast<double>(planes);
  state.counters["normals_ms"] = normals_ms / static_cast<double>(n);
  state.counters["segment_ms"] = segment_ms / static_cast<double>(n);
}

}  // namespace

// The synthetic table view's camera, as tests/test_recon.cpp makes it: N10-sized at 580 px.
const facet::sensor::PinholeCamera kSyntheticCamera{
    .width = 752, .height = 480, .fx = 580.0, .fy = 580.0, .cx = 375.5, .cy = 239.5};

int main(int argc, char** argv) {
  // Both pipelines allocate tens of MB per call. With glibc's default (dynamic) mmap threshold they
  // sometimes get fresh pages each call and pay ~70 ms of page faults (PCL measured 30 vs 105 ms on the
  // same cloud); keeping freed memory in the heap, as a long-running process on the robot would, makes
  // the rows stable and is the fastest honest setting for both.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  static std::vector<Input> inputs;
  inputs.reserve(19);
  {
    const auto scene =
        facet::brep::BRep::build(facet::brep::shapes::tableScene(1.2, 0.8, facet::brep::shapes::sampleObjects()));
    Input in{"table_752x480",
             facet::recon::renderCloud(scene, kSyntheticCamera, lookAt({0.15, -0.75, 0.85}, {0, 0, 0})), nullptr};
    in.cloud.intrinsics.reset();  // like a PCD: estimated inside the timed call
    inputs.push_back(std::move(in));
  }
  const std::filesystem::path real = std::filesystem::path(FACET_SHARED_DATA_DIR) / "real";
  for (const char* name : {"laptop_box_floor_0", "laptop_box_floor_1", "table_mug_stereo"}) {
    const auto path = real / (std::string(name) + ".pcd");
    if (!std::filesystem::exists(path)) {
      fmt::print(stderr, "bench_recon: {} not found, its rows are left out\n", path.string());
      continue;
    }
    inputs.push_back({name, facet::recon::loadPcd(path), nullptr});
  }
  // The real posed sequence: depth registered into the colour camera (a grid of one-pixel holes).
  const std::filesystem::path apc = real / "apc_shelf";
  if (std::filesystem::exists(apc / "intrinsics.txt")) {
    facet::sensor::PinholeCamera K = facet::recon::loadIntrinsics(apc / "intrinsics.txt");
    for (int k = 0; k < 15; ++k) {
      const std::string frame = fmt::format("frame-{:06}", k);
      const facet::recon::DepthImage16 depth = facet::recon::loadDepthPng(apc / (frame + ".depth.png"));
      K.width = depth.width;
      K.height = depth.height;
      inputs.push_back({"apc_shelf/" + frame,
                        facet::recon::cloudFromDepth(depth.data, depth.width, depth.height, K, 0.0001), nullptr});
    }
  } else {
    fmt::print(stderr, "bench_recon: {} not found, its rows are left out\n", apc.string());
  }
  for (auto& in : inputs) in.pcl_cloud = toPcl(in.cloud);
  for (const auto& in : inputs) {
    benchmark::RegisterBenchmark(("recon/facet/" + in.name).c_str(), benchFacet, &in)
        ->Unit(benchmark::kMillisecond)
        ->Repetitions(7)
        ->ReportAggregatesOnly(true);
    benchmark::RegisterBenchmark(("recon/pcl/" + in.name).c_str(), benchPcl, &in)
        ->Unit(benchmark::kMillisecond)
        ->Repetitions(5)
        ->ReportAggregatesOnly(true);
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
