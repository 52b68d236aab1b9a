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
constexpr const char* kEventNames[] = {"none", "add", "remove", "move", "arm", "occlude", "bad"};
enum class Bad {
  kNonRigidPose,
  kTruncatedCloud,
  kUnknownHypothesis,
  kReconFault,
  kSubmitFault,
  kAllocFault,
  kDeviceLost
};
constexpr const char* kBadNames[] = {"non_rigid_pose",       "truncated_cloud",         "unknown_hypothesis",
                                     "reconstruction_fault", "vulkan_submission_fault", "vulkan_allocation_fault",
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

// The soak's options (CLI11 writes into them).
struct SoakOptions {
  int views = 10000, warmup = 500;
  std::uint64_t seed = 1;
  double max_rss_growth_mb = 1.0, max_p99_ratio = 2.0;
  std::string json_path;
  bool cpu = false, with_device_lost = false;
};

// What the views left: events and bad views by kind, the failures, the good views' times and the
// resident memory after warm-up. The records are reserved: the soak's own records must not grow RSS.
struct SoakRecord {
  std::vector<double> good_ms, rss_after_warmup;
  std::map<std::string, int> events, bad_counts;
  int unexpected = 0, invalid = 0, not_rejected = 0, changed_by_bad = 0;
  // Growth after warm-up: the median resident size over the last tenth of the views minus the median
  // over the first tenth after warm-up. A bounded working set, including the transient peaks of a
  // large view, reads as about 0; a leak of n bytes per view as n times the views in between.
  double rss_warm = 0, rss_max = 0, rss_end = 0;
  nlohmann::json rss_curve = nlohmann::json::array();
  std::size_t max_world_faces = 0;
};

// The tracker as the simulation runs it, on the soak's table.
TrackerConfig soakConfig(const sim::RunParams& run, const Soak& soak, bool cpu) {
  TrackerConfig config;
  config.sensor = run.sensor.sensor;
  config.change = run.change;
  config.update = run.update;
  config.reconstruction = run.recon;
  config.working_surface = sim::tableFace(soak.state.table);
  config.projector.backend = cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
  return config;
}

// This view's change to the scene, drawn (kNone where the drawn change cannot be made).
Event drawEvent(Soak& soak, const Eigen::Isometry3d& T) {
  const int roll = static_cast<int>(soak.rng() % 100);
  Event e = roll < 30   ? Event::kNone
            : roll < 45 ? Event::kAdd
            : roll < 58 ? Event::kRemove
            : roll < 72 ? Event::kMove
            : roll < 82 ? Event::kArm
            : roll < 90 ? Event::kOcclude
                        : Event::kBad;
  switch (e) {
    case Event::kAdd:
      if (!soak.add()) e = Event::kNone;
      break;
    case Event::kRemove:
      if (!soak.remove()) e = Event::kNone;
      break;
    case Event::kMove:
      if (!soak.move()) e = Event::kNone;
      break;
    case Event::kArm:
      soak.arm();
      break;
    case Event::kOcclude:
      soak.occlude(T);
      break;
    default:
      break;
  }
  return e;
}

// A bad view of a drawn kind: it must end in facet::Error and leave the world bit-identical.
void badView(const SoakOptions& o, Soak& soak, SceneTracker& tracker, sim::Capture& cap, const Eigen::Isometry3d& T,
             int v, SoakRecord& rec) {
  const auto kind = static_cast<Bad>(soak.rng() % (o.with_device_lost ? 7 : 6));
  ++rec.bad_counts[kBadNames[static_cast<int>(kind)]];
  Eigen::Isometry3d pose = T;
  std::vector<scene::Hypothesis> hyps;
  switch (kind) {
    case Bad::kNonRigidPose:
      pose.linear() *= 1.05;
      break;
    case Bad::kTruncatedCloud:
      cap.cloud.points.resize(cap.cloud.points.size() / 2);
      break;
    case Bad::kUnknownHypothesis:
      hyps.push_back({7, "no-such-model", Eigen::Isometry3d::Identity()});
      break;
    case Bad::kReconFault:
      fault::failNth(fault::Site::kReconstruction, 1);
      break;
    case Bad::kSubmitFault:
      fault::failNth(fault::Site::kVulkanSubmission, 1);
      break;
    case Bad::kAllocFault:
      fault::failNth(fault::Site::kVulkanAllocation, 1);
      break;
    case Bad::kDeviceLost:
      fault::failNth(fault::Site::kVulkanDeviceLost, 1);
      break;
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
  const bool may_pass = kind == Bad::kAllocFault || (o.cpu && (kind == Bad::kSubmitFault || kind == Bad::kDeviceLost));
  if (!threw && !may_pass) {
    ++rec.not_rejected;
    std::fprintf(stderr, "view %d: bad view '%s' was accepted\n", v, kBadNames[static_cast<int>(kind)]);
  }
  if (threw && (brep::toJson(tracker.world()) != before || tracker.views() != views_before)) ++rec.changed_by_bad;
}

// A good view, timed after warm-up; false (and counted) where it failed.
bool goodView(const SoakOptions& o, SceneTracker& tracker, const sim::Capture& cap, const Eigen::Isometry3d& T, int v,
              SoakRecord& rec) {
  const auto t0 = std::chrono::steady_clock::now();
  try {
    tracker.integrate(cap.cloud, T);
  } catch (const Error& err) {
    ++rec.unexpected;
    std::fprintf(stderr, "view %d: unexpected failure: %s\n", v, err.what());
    return false;
  }
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (v >= o.warmup) rec.good_ms.push_back(ms);
  return true;
}

// After a view: the world's validity and size, and the resident memory.
void recordAfterView(const SoakOptions& o, const Soak& soak, const SceneTracker& tracker, int v, SoakRecord& rec) {
  if (!tracker.world().validate().empty()) ++rec.invalid;
  rec.max_world_faces = std::max(rec.max_world_faces, tracker.world().faces().size());
  const double rss = residentMb();
  if (v == o.warmup) rec.rss_warm = rss;
  if (v >= o.warmup) rec.rss_max = std::max(rec.rss_max, rss);
  if (v >= o.warmup) rec.rss_after_warmup.push_back(rss);
  rec.rss_end = rss;
  if (v % 100 == 0 || v == o.views - 1) {
    rec.rss_curve.push_back({{"view", v}, {"rss_mb", rss}, {"world_faces", tracker.world().faces().size()}});
    std::fprintf(stderr, "view %d: rss %.1f MB, world %zu faces, %zu objects\n", v, rss, tracker.world().faces().size(),
                 soak.state.objects.size());
  }
}

// The figures as one JSON document (stdout, and --json), then the checks; the exit status.
int reportAndCheck(const SoakOptions& o, const SceneTracker& tracker, const SoakRecord& rec, double wall_s) {
  const std::vector<double>& good_ms = rec.good_ms;
  const std::vector<double>& rss_after_warmup = rec.rss_after_warmup;
  const double median = quantile(good_ms, 0.5), p99 = quantile(good_ms, 0.99);
  const std::size_t tenth = std::max<std::size_t>(1, rss_after_warmup.size() / 10);
  const double rss_first_tenth =
      quantile({rss_after_warmup.begin(),
                rss_after_warmup.begin() + static_cast<long>(std::min(tenth, rss_after_warmup.size()))},
               0.5);
  const double rss_last_tenth = quantile(
      {rss_after_warmup.end() - static_cast<long>(std::min(tenth, rss_after_warmup.size())), rss_after_warmup.end()},
      0.5);
  const double growth = rss_last_tenth - rss_first_tenth;
  nlohmann::json out = {{"views", o.views},
                        {"warmup", o.warmup},
                        {"seed", o.seed},
                        {"projector", tracker.projectorName()},
                        {"events", rec.events},
                        {"bad_views", rec.bad_counts},
                        {"unexpected_failures", rec.unexpected},
                        {"bad_views_not_rejected", rec.not_rejected},
                        {"bad_views_that_changed_the_world", rec.changed_by_bad},
                        {"invalid_world_after_view", rec.invalid},
                        {"max_world_faces", rec.max_world_faces},
                        {"rss_after_warmup_mb", rec.rss_warm},
                        {"rss_max_after_warmup_mb", rec.rss_max},
                        {"rss_end_mb", rec.rss_end},
                        {"rss_median_first_tenth_mb", rss_first_tenth},
                        {"rss_median_last_tenth_mb", rss_last_tenth},
                        {"rss_growth_mb", growth},
                        {"good_view_ms",
                         {{"median", median},
                          {"p95", quantile(good_ms, 0.95)},
                          {"p99", p99},
                          {"max", good_ms.empty() ? 0.0 : *std::max_element(good_ms.begin(), good_ms.end())},
                          {"count", good_ms.size()}}},
                        {"p99_over_median", median > 0 ? p99 / median : 0.0},
                        {"wall_s", wall_s},
                        {"rss_curve", rec.rss_curve}};
  const std::string text = out.dump(1);
  std::printf("%s\n", text.c_str());
  if (!o.json_path.empty()) std::ofstream(o.json_path) << text << "\n";
  std::vector<std::string> failures;
  if (rec.unexpected) failures.push_back(fmt::format("{} good views failed", rec.unexpected));
  if (rec.not_rejected) failures.push_back(fmt::format("{} bad views were accepted", rec.not_rejected));
  if (rec.changed_by_bad) failures.push_back(fmt::format("{} bad views changed the world", rec.changed_by_bad));
  if (rec.invalid) failures.push_back(fmt::format("the world failed validate() after {} views", rec.invalid));
  if (growth > o.max_rss_growth_mb) failures.push_back(fmt::format("resident memory grew {:.2f} MB", growth));
  if (o.max_p99_ratio > 0 && median > 0 && p99 > o.max_p99_ratio * median) {
    failures.push_back(fmt::format("p99 {:.1f} ms is over {} x the median {:.1f} ms", p99, o.max_p99_ratio, median));
  }
  for (const auto& f : failures) std::fprintf(stderr, "SOAK FAIL: %s\n", f.c_str());
  if (failures.empty()) std::fprintf(stderr, "SOAK PASS: %d views\n", o.views);
  return failures.empty() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"facet soak: many views with changes, bad views and faults through SceneTracker"};
  SoakOptions o;
  app.add_option("--views", o.views, "views to integrate")->check(CLI::PositiveNumber);
  app.add_option("--warmup", o.warmup, "views before memory and times count")->check(CLI::NonNegativeNumber);
  app.add_option("--seed", o.seed, "scene, pose and event draws");
  app.add_option("--max-rss-growth-mb", o.max_rss_growth_mb, "allowed resident-memory growth after warm-up");
  app.add_option("--max-p99-ratio", o.max_p99_ratio, "allowed p99 / median of the good views' time (0: not checked)");
  app.add_option("--json", o.json_path, "write the figures here too");
  app.add_flag("--cpu", o.cpu, "CPU reference projector for the tracker and the sensor (no Vulkan)");
  // Off by default: on lavapipe every re-opened device costs resident memory (about 140 KB in the
  // 10,000-view run), which would swamp facet's own figures. With it, the soak checks that every lost
  // device is replaced cleanly.
  app.add_flag("--with-device-lost", o.with_device_lost, "also lose the Vulkan device in some bad views");
  CLI11_PARSE(app, argc, argv);
  if (o.warmup >= o.views) o.warmup = o.views / 5;
  ::setenv("FACET_VK_VALIDATION", "fatal", 0);

  try {
    Soak soak(o.seed);
    sim::RunParams run;
    run.projector.backend = o.cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
    sim::SimulatedN10 n10(run.sensor, run.projector);
    SceneTracker tracker(soakConfig(run, soak, o.cpu));
    for (int i = 0; i < 4; ++i) soak.add();

    SoakRecord rec;
    rec.good_ms.reserve(static_cast<std::size_t>(o.views));
    rec.rss_after_warmup.reserve(static_cast<std::size_t>(o.views));
    const auto t_start = std::chrono::steady_clock::now();
    for (int v = 0; v < o.views; ++v) {
      soak.state.arm.reset();
      const Eigen::Isometry3d T = soak.pose();
      const Event e = drawEvent(soak, T);
      ++rec.events[kEventNames[static_cast<int>(e)]];
      const sim::TruthScene truth = sim::buildTruth(soak.state, soak.database);
      sim::Capture cap = n10.capture(truth.brep, T, soak.rng());

      if (e == Event::kBad) {
        badView(o, soak, tracker, cap, T, v, rec);
      } else if (!goodView(o, tracker, cap, T, v, rec)) {
        continue;
      }
      recordAfterView(o, soak, tracker, v, rec);
    }
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    return reportAndCheck(o, tracker, rec, wall_s);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "soak: %s\n", e.what());
    return 2;
  }
}
