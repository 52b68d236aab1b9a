// Soak: thousands of views of a changing simulated scene through SceneTracker::integrate(cloud, ...),
// with bad views and injected faults mixed in (a lost device too, with --with-device-lost). Checks, and prints as one JSON document:
//   - the world model passes validate() after every view;
//   - every bad view ends in facet::Error and leaves the world bit-identical; no good view fails
//     (with FACET_VK_VALIDATION=fatal, which this program sets, a validation message fails a view);
//   - resident memory after warm-up grows by at most --max-rss-growth-mb (median over the last tenth of
//     the views against the median over the first tenth after warm-up; peaks are reported too);
//   - the p99 time of a good view (reconstruct + integrate) is within --max-p99-ratio of the median.
// Exit status 0 when every check holds. ctest runs a short soak; `make soak` the 10,000-view one.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>

#include "facet/brep/io.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"
#include "facet/core/fault.hpp"
#include "facet/sensor/camera.hpp"
#include "facet/sim/objects.hpp"
#include "facet/sim/run.hpp"
#include "facet/sim/scene.hpp"
#include "facet/sim/sensor.hpp"
#include "facet/tracker/tracker.hpp"

namespace {

using namespace facet;

double residentMb() {
  long pages = 0, resident = 0;
  if (std::FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return static_cast<double>(resident) * static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5)];
}

enum class Event { kNone, kAdd, kRemove, kMove, kArm, kOcclude, kBad };
enum class Bad { kNonRigidPose, kTruncatedCloud, kUnknownHypothesis, kReconFault, kSubmitFault, kAllocFault, kDeviceLost };
constexpr const char* kBadNames[] = {"non_rigid_pose",          "truncated_cloud",         "unknown_hypothesis",
                                     "reconstruction_fault",    "vulkan_submission_fault", "vulkan_allocation_fault",
                                     "vulkan_device_lost"};

struct Soak {
  std::mt19937_64 rng;
  brep::ObjectDatabase database = sim::builtinObjects();
  sim::SceneState state;
  int next_object = 0;

  explicit Soak(std::uint64_t seed) : rng(seed) {}
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); }

  bool add() {
    if (state.objects.size() >= 7) return false;
    const auto& model = database[rng() % database.size()].name;
    const auto pose = sim::freePose(state, database, model, rng());
    if (!pose) return false;
    state.objects.push_back({fmt::format("o{}", next_object++), model, *pose, 0});
    return true;
  }
  bool remove() {
    if (state.objects.size() <= 2) return false;
    state.objects.erase(state.objects.begin() + static_cast<long>(rng() % state.objects.size()));
    return true;
  }
  bool move() {
    if (state.objects.empty()) return false;
    auto& o = state.objects[rng() % state.objects.size()];
    const auto pose = sim::freePose(state, database, o.model, rng(), {}, o.id);
    if (!pose) return false;
    o.pose = *pose;
    ++o.version;
    return true;
  }
  void arm() {
    const double side = rng() % 2 ? 1.0 : -1.0;
    state.arm = sim::makeArm({side * 0.6, uniform(-0.1, 0.3)}, {uniform(-0.15, 0.15), uniform(0.0, 0.2)});
  }
  void occlude(const Eigen::Isometry3d& T_world_cam) {  // a box held between the camera and the table
    sim::Arm a;
    Eigen::Isometry3d T = T_world_cam;
    T.translation() = T_world_cam * Eigen::Vector3d(uniform(-0.08, 0.08), uniform(-0.05, 0.05), uniform(0.3, 0.45));
    a.faces = brep::shapes::box({0.08, 0.06, 0.04}, T);
    state.arm = a;
  }
  Eigen::Isometry3d pose() {
    const Eigen::Vector3d eye(uniform(-0.35, 0.35), uniform(-0.65, -0.4), uniform(0.55, 0.8));
    const Eigen::Vector3d target(uniform(-0.15, 0.15), uniform(0.0, 0.15), 0.0);
    return sensor::lookAt(eye, target);
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"facet soak: many views with changes, bad views and faults through SceneTracker"};
  int views = 10000, warmup = 500;
  std::uint64_t seed = 1;
  double max_rss_growth_mb = 1.0, max_p99_ratio = 2.0;
  std::string json_path;
  bool cpu = false, with_device_lost = false;
  app.add_option("--views", views, "views to integrate")->check(CLI::PositiveNumber);
  app.add_option("--warmup", warmup, "views before memory and times count")->check(CLI::NonNegativeNumber);
  app.add_option("--seed", seed, "scene, pose and event draws");
  app.add_option("--max-rss-growth-mb", max_rss_growth_mb, "allowed resident-memory growth after warm-up");
  app.add_option("--max-p99-ratio", max_p99_ratio, "allowed p99 / median of the good views' time (0: not checked)");
  app.add_option("--json", json_path, "write the figures here too");
  app.add_flag("--cpu", cpu, "CPU reference projector for the tracker and the sensor (no Vulkan)");
  // Off by default: on lavapipe every re-opened device costs resident memory (about 140 KB in the
  // 10,000-view run), which would swamp facet's own figures. With it, the soak checks that every lost
  // device is replaced cleanly.
  app.add_flag("--with-device-lost", with_device_lost, "also lose the Vulkan device in some bad views");
  CLI11_PARSE(app, argc, argv);
  if (warmup >= views) warmup = views / 5;
  ::setenv("FACET_VK_VALIDATION", "fatal", 0);

  try {
    Soak soak(seed);
    sim::RunParams run;
    run.projector.backend = cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
    sim::SimulatedN10 n10(run.sensor, run.projector);
    TrackerConfig config;
    config.sensor = run.sensor.sensor;
    config.change = run.change;
    config.update = run.update;
    config.reconstruction = run.recon;
    config.working_surface = sim::tableFace(soak.state.table);
    config.projector.backend = cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
    SceneTracker tracker(config);
    for (int i = 0; i < 4; ++i) soak.add();

    std::vector<double> good_ms, rss_after_warmup;  // reserved: the soak's own records must not grow RSS
    good_ms.reserve(static_cast<std::size_t>(views));
    rss_after_warmup.reserve(static_cast<std::size_t>(views));
    std::map<std::string, int> events, bad_counts;
    int unexpected = 0, invalid = 0, not_rejected = 0, changed_by_bad = 0;
    // Growth after warm-up: the median resident size over the last tenth of the views minus the median
    // over the first tenth after warm-up. A bounded working set, including the transient peaks of a
    // large view, reads as about 0; a leak of n bytes per view as n times the views in between.
    double rss_warm = 0, rss_max = 0, rss_end = 0;
    nlohmann::json rss_curve = nlohmann::json::array();
    std::size_t max_world_faces = 0;
    const auto t_start = std::chrono::steady_clock::now();
    for (int v = 0; v < views; ++v) {
      soak.state.arm.reset();
      const Eigen::Isometry3d T = soak.pose();
      const int roll = static_cast<int>(soak.rng() % 100);
      Event e = roll < 30 ? Event::kNone : roll < 45 ? Event::kAdd : roll < 58 ? Event::kRemove : roll < 72 ? Event::kMove
              : roll < 82 ? Event::kArm : roll < 90 ? Event::kOcclude : Event::kBad;
      switch (e) {
        case Event::kAdd: if (!soak.add()) e = Event::kNone; break;
        case Event::kRemove: if (!soak.remove()) e = Event::kNone; break;
        case Event::kMove: if (!soak.move()) e = Event::kNone; break;
        case Event::kArm: soak.arm(); break;
        case Event::kOcclude: soak.occlude(T); break;
        default: break;
      }
      constexpr const char* kEventNames[] = {"none", "add", "remove", "move", "arm", "occlude", "bad"};
      ++events[kEventNames[static_cast<int>(e)]];
      const sim::TruthScene truth = sim::buildTruth(soak.state, soak.database);
      sim::Capture cap = n10.capture(truth.brep, T, soak.rng());

      if (e == Event::kBad) {
        const auto kind = static_cast<Bad>(soak.rng() % (with_device_lost ? 7 : 6));
        ++bad_counts[kBadNames[static_cast<int>(kind)]];
        Eigen::Isometry3d pose = T;
        std::vector<update::Hypothesis> hyps;
        switch (kind) {
          case Bad::kNonRigidPose: pose.linear() *= 1.05; break;
          case Bad::kTruncatedCloud: cap.cloud.points.resize(cap.cloud.points.size() / 2); break;
          case Bad::kUnknownHypothesis: hyps.push_back({7, "no-such-model", Eigen::Isometry3d::Identity()}); break;
          case Bad::kReconFault: fault::failNth(fault::Site::kReconstruction, 1); break;
          case Bad::kSubmitFault: fault::failNth(fault::Site::kVulkanSubmission, 1); break;
          case Bad::kAllocFault: fault::failNth(fault::Site::kVulkanAllocation, 1); break;
          case Bad::kDeviceLost: fault::failNth(fault::Site::kVulkanDeviceLost, 1); break;
        }
        const std::string before = brep::toJson(tracker.world());
        const std::uint32_t views_before = tracker.views();
        bool threw = false;
        try {
          tracker.integrate(cap.cloud, pose, hyps);
        } catch (const Error&) {
          threw = true;
        }
        fault::clear();
        // Without an allocation that view needed nothing new (buffers are reused): no fault, a good view.
        const bool may_pass =
            kind == Bad::kAllocFault || (cpu && (kind == Bad::kSubmitFault || kind == Bad::kDeviceLost));
        if (!threw && !may_pass) {
          ++not_rejected;
          std::fprintf(stderr, "view %d: bad view '%s' was accepted\n", v, kBadNames[static_cast<int>(kind)]);
        }
        if (threw && (brep::toJson(tracker.world()) != before || tracker.views() != views_before)) ++changed_by_bad;
      } else {
        const auto t0 = std::chrono::steady_clock::now();
        try {
          tracker.integrate(cap.cloud, T);
        } catch (const Error& err) {
          ++unexpected;
          std::fprintf(stderr, "view %d: unexpected failure: %s\n", v, err.what());
          continue;
        }
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        if (v >= warmup) good_ms.push_back(ms);
      }
      if (!tracker.world().validate().empty()) ++invalid;
      max_world_faces = std::max(max_world_faces, tracker.world().faces().size());
      const double rss = residentMb();
      if (v == warmup) rss_warm = rss;
      if (v >= warmup) rss_max = std::max(rss_max, rss);
      if (v >= warmup) rss_after_warmup.push_back(rss);
      rss_end = rss;
      if (v % 100 == 0 || v == views - 1) {
        rss_curve.push_back({{"view", v}, {"rss_mb", rss}, {"world_faces", tracker.world().faces().size()}});
        std::fprintf(stderr, "view %d: rss %.1f MB, world %zu faces, %zu objects\n", v, rss,
                     tracker.world().faces().size(), soak.state.objects.size());
      }
    }
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    const double median = quantile(good_ms, 0.5), p99 = quantile(good_ms, 0.99);
    const std::size_t tenth = std::max<std::size_t>(1, rss_after_warmup.size() / 10);
    const double rss_first_tenth = quantile({rss_after_warmup.begin(), rss_after_warmup.begin() + static_cast<long>(std::min(tenth, rss_after_warmup.size()))}, 0.5);
    const double rss_last_tenth = quantile({rss_after_warmup.end() - static_cast<long>(std::min(tenth, rss_after_warmup.size())), rss_after_warmup.end()}, 0.5);
    const double growth = rss_last_tenth - rss_first_tenth;
    nlohmann::json out = {
        {"views", views}, {"warmup", warmup}, {"seed", seed}, {"projector", tracker.projectorName()},
        {"events", events}, {"bad_views", bad_counts}, {"unexpected_failures", unexpected},
        {"bad_views_not_rejected", not_rejected}, {"bad_views_that_changed_the_world", changed_by_bad},
        {"invalid_world_after_view", invalid}, {"max_world_faces", max_world_faces},
        {"rss_after_warmup_mb", rss_warm}, {"rss_max_after_warmup_mb", rss_max}, {"rss_end_mb", rss_end},
        {"rss_median_first_tenth_mb", rss_first_tenth}, {"rss_median_last_tenth_mb", rss_last_tenth},
        {"rss_growth_mb", growth},
        {"good_view_ms", {{"median", median}, {"p95", quantile(good_ms, 0.95)}, {"p99", p99},
                          {"max", good_ms.empty() ? 0.0 : *std::max_element(good_ms.begin(), good_ms.end())},
                          {"count", good_ms.size()}}},
        {"p99_over_median", median > 0 ? p99 / median : 0.0}, {"wall_s", wall_s}, {"rss_curve", rss_curve}};
    const std::string text = out.dump(1);
    std::printf("%s\n", text.c_str());
    if (!json_path.empty()) std::ofstream(json_path) << text << "\n";
    std::vector<std::string> failures;
    if (unexpected) failures.push_back(fmt::format("{} good views failed", unexpected));
    if (not_rejected) failures.push_back(fmt::format("{} bad views were accepted", not_rejected));
    if (changed_by_bad) failures.push_back(fmt::format("{} bad views changed the world", changed_by_bad));
    if (invalid) failures.push_back(fmt::format("the world failed validate() after {} views", invalid));
    if (growth > max_rss_growth_mb) failures.push_back(fmt::format("resident memory grew {:.2f} MB", growth));
    if (max_p99_ratio > 0 && median > 0 && p99 > max_p99_ratio * median) {
      failures.push_back(fmt::format("p99 {:.1f} ms is over {} x the median {:.1f} ms", p99, max_p99_ratio, median));
    }
    for (const auto& f : failures) std::fprintf(stderr, "SOAK FAIL: %s\n", f.c_str());
    if (failures.empty()) std::fprintf(stderr, "SOAK PASS: %d views\n", views);
    return failures.empty() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "soak: %s\n", e.what());
    return 2;
  }
}
