// Real sequences: the tracker's whole state through save/load, and `facet track` killed and resumed,
// on bad sequences and bad state files. The sequence is the project's copy of the APC shelf
// (data/real/apc_shelf, the demo's), so these run wherever the project is checked out.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/core/fault.hpp"
#include "facet/recon/cloud.hpp"
#include "facet/recon/io.hpp"
#include "facet/tracker/sequence.hpp"
#include "facet/tracker/tracker.hpp"

namespace facet {
namespace {

namespace fs = std::filesystem;

const fs::path kSource = FACET_SOURCE_DIR;
const fs::path kApc = kSource / "data" / "real" / "apc_shelf";
const fs::path kConfig = kSource / "calib" / "tracker_sr300.json";

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("facet_track_{}_{}", name, ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TrackerConfig apcConfig() {
  TrackerConfig c = TrackerConfig::fromFile(kConfig);
  sensor::PinholeCamera K = recon::loadIntrinsics(kApc / "intrinsics.txt");
  K.width = 640;
  K.height = 480;
  c.sensor.camera = sensor::StereoCamera::rectified(K, c.sensor.camera.baseline_m());
  c.projector.validation = true;
  return c;
}

struct Frames {
  sequence::Sequence seq = sequence::open(kApc);
  recon::OrganizedCloud cloud(std::size_t k, const TrackerConfig& c) const {
    return sequence::loadCloud(seq.views[k], c.sensor.camera.left, 0.0001);
  }
  /// Integrates frames [first, last) at their reported poses, frame k at time k s.
  void feed(SceneTracker& tracker, std::size_t first, std::size_t last) const {
    for (std::size_t k = first; k < last; ++k)
      tracker.integrate(cloud(k, tracker.config()), seq.views[k].T_world_cam, {}, static_cast<double>(k));
  }
};

std::string sets(const ViewReport& r) {
  return fmt::format("A {} V {} R {} O {} deleted {} world {}", fmt::join(r.changes.added, ","),
                     fmt::join(r.changes.validated, ","), fmt::join(r.changes.removed, ","),
                     fmt::join(r.changes.occluded, ","), r.update.deleted.size(), r.world_faces);
}

// The depth spread each view reports (from histograms, to 0.05 mm) is the median absolute deviation
// of the measured depth from φ(W)'s, computed here exactly with nth_element on the same pixels.
TEST(TrackerReport, DepthSpreadIsTheRobustSpreadOfTheMeasuredDepthAboutTheWorld) {
  const TrackerConfig config = apcConfig();
  const Frames f;
  SceneTracker tracker(config);
  f.feed(tracker, 0, 1);
  int compared = 0;
  for (std::size_t k = 1; k < 4; ++k) {
    const recon::OrganizedCloud cloud = f.cloud(k, config);
    const ViewReport r = tracker.integrate(cloud, f.seq.views[k].T_world_cam, {}, static_cast<double>(k));
    std::vector<float> measured, residuals;
    recon::depthOf(cloud, measured);
    const scene::Projection& pw = tracker.lastWorldProjection();
    for (std::size_t i = 0; i < measured.size(); ++i) {
      if (pw.face_id[i] == brep::kNoFace || !std::isfinite(measured[i])) continue;
      if (std::abs(measured[i] - pw.depth_m[i]) <= 0.1f) residuals.push_back(measured[i] - pw.depth_m[i]);
    }
    ASSERT_GE(residuals.size(), 100u) << "view " << k + 1;
    const auto mid = residuals.begin() + static_cast<std::ptrdiff_t>(residuals.size() / 2);
    std::nth_element(residuals.begin(), mid, residuals.end());
    const float median = *mid;
    for (float& x : residuals) x = std::abs(x - median);
    std::nth_element(residuals.begin(), mid, residuals.end());
    EXPECT_NEAR(r.depth_spread_m, 1.4826 * static_cast<double>(*mid), 2e-5) << "view " << k + 1;
    EXPECT_GT(r.depth_spread_m, 1e-3) << "view " << k + 1;  // a real sensor's millimetres, not a zero
    ++compared;
  }
  EXPECT_EQ(compared, 3);
}

// A tracker saved after three views and loaded into a fresh one integrates the next views exactly as
// the one that went on: the same sets, the same world, byte for byte.
TEST(TrackerState, SavedAndLoadedGoesOnExactlyAsTheOriginal) {
  const TrackerConfig config = apcConfig();
  const Frames f;
  SceneTracker a(config);
  f.feed(a, 0, 3);
  const fs::path dir = scratch("state");
  a.save(dir / "state.json");
  SceneTracker b(config);
  b.load(dir / "state.json");
  EXPECT_EQ(b.views(), 3u);
  EXPECT_EQ(b.stateJson(), a.stateJson());
  for (std::size_t k = 3; k < 6; ++k) {
    const ViewReport ra = a.integrate(f.cloud(k, config), f.seq.views[k].T_world_cam, {}, static_cast<double>(k));
    const ViewReport rb = b.integrate(f.cloud(k, config), f.seq.views[k].T_world_cam, {}, static_cast<double>(k));
    EXPECT_EQ(sets(rb), sets(ra)) << "view " << k + 1;
    EXPECT_EQ(rb.view, ra.view);
  }
  EXPECT_EQ(brep::toJson(b.world()), brep::toJson(a.world()));
  EXPECT_EQ(b.stateJson(), a.stateJson());
  // A plain world file still loads (a fresh history), as `facet update --world` gives it.
  brep::save(a.world(), dir / "world.json");
  SceneTracker c(config);
  c.load(dir / "world.json");
  EXPECT_EQ(brep::toJson(c.world()), brep::toJson(a.world()));
  EXPECT_EQ(c.views(), 0u);
  fs::remove_all(dir);
}

// What load refuses, naming the field, with the tracker left exactly as it was.
TEST(TrackerState, AnotherConfigurationOrACorruptFileIsRefusedAndChangesNothing) {
  const TrackerConfig config = apcConfig();
  const Frames f;
  SceneTracker saved(config);
  saved.integrate(f.cloud(0, config), f.seq.views[0].T_world_cam);
  saved.integrate(f.cloud(1, config), f.seq.views[1].T_world_cam);
  const fs::path dir = scratch("refuse");
  saved.save(dir / "state.json");
  const std::string good = slurp(dir / "state.json");

  SceneTracker t(config);
  t.integrate(f.cloud(5, config), f.seq.views[5].T_world_cam);
  const std::string before = t.stateJson();
  const auto refusal = [&](const std::string& text) -> std::string {
    std::ofstream(dir / "bad.json") << text;
    try {
      t.load(dir / "bad.json");
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidFile) << e.what();
      EXPECT_EQ(t.stateJson(), before) << "a refused state changed the tracker";
      return e.what();
    }
    ADD_FAILURE() << "accepted: " << text.substr(0, 200);
    return {};
  };
  EXPECT_NE(refusal(good.substr(0, good.size() / 2)).find("bad.json"), std::string::npos);  // truncated by a crash
  nlohmann::json j = nlohmann::json::parse(good);
  {
    nlohmann::json k = j;
    k["version"] = 99;
    EXPECT_NE(refusal(k.dump()).find("'version' 99"), std::string::npos);
  }
  {
    nlohmann::json k = j;
    k["history"][0]["face"] = 999999;
    EXPECT_NE(refusal(k.dump()).find("history[0]: 'face' 999999 is not a face of the state's world"),
              std::string::npos);
  }
  {
    nlohmann::json k = j;
    k["history"][1]["missed_views"] = -1;
    EXPECT_NE(refusal(k.dump()).find("history[1]: 'missed_views'"), std::string::npos);
  }
  {
    nlohmann::json k = j;
    k["config"]["change"]["phi"]["depth_tol_m"] = 0.02;  // edited by hand: the hash no longer matches either
    EXPECT_NE(refusal(k.dump()).find("'config.change.phi.depth_tol_m' differs"), std::string::npos);
  }
  {
    nlohmann::json k = j;
    k.erase("recognitions");
    EXPECT_NE(refusal(k.dump()).find("missing field 'recognitions'"), std::string::npos);
  }
  // A state saved by a tracker configured otherwise (another deletion policy) names the field.
  TrackerConfig aging = config;
  aging.update.policy = update::DeletionPolicy::kAging;
  SceneTracker other(aging);
  EXPECT_THROW(
      {
        try {
          other.load(dir / "state.json");
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("'config.update.policy' differs"), std::string::npos) << e.what();
          throw;
        }
      },
      Error);
  EXPECT_EQ(other.views(), 0u);
  EXPECT_TRUE(other.world().faces().empty());
  fs::remove_all(dir);
}

// The recogniser stage's hypotheses ride in the state: IDs, view counts, poses and scores come back
// exactly, and the next hypothesis ID with them; one naming a model the database lacks is refused.
TEST(TrackerState, HypothesesComeBackWithTheirIdsViewsAndScores) {
  TrackerConfig config = apcConfig();
  config.recognize = true;
  const brep::ObjectDatabase db = brep::ObjectDatabase::load(kSource / "tests" / "data" / "recog_objects");
  const Frames f;
  SceneTracker a(config, db);
  a.integrate(f.cloud(0, config), f.seq.views[0].T_world_cam);
  nlohmann::json j = nlohmann::json::parse(a.stateJson());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(1.5, 0.01, 1.1);
  recog::Recognition r;
  r.hypothesis = {.id = 7, .model = "cube_100", .T_world_model = T};
  r.views = 4;
  r.explained_faces = {2, 5};
  r.score = {.coverage = 0.61,
             .explained_area_m2 = 0.0123,
             .explained_model_faces = 3,
             .violation = 0.01,
             .see_through = 0.02,
             .seen_samples = 12,
             .rms_m = 0.0011,
             .on_table = true};
  j["recognitions"] = recog::recognitionsToJson({r});
  j["next_hypothesis"] = 9;
  const fs::path dir = scratch("hyp");
  std::ofstream(dir / "state.json") << j.dump(1);
  SceneTracker b(config, db);
  b.load(dir / "state.json");
  ASSERT_EQ(b.recognitions().size(), 1u);
  const recog::Recognition& back = b.recognitions().front();
  EXPECT_EQ(back.hypothesis.id, 7u);
  EXPECT_EQ(back.views, 4);
  EXPECT_EQ(back.explained_faces, r.explained_faces);
  EXPECT_TRUE(back.hypothesis.T_world_model.isApprox(T, 1e-15));
  EXPECT_EQ(back.score.rms_m, 0.0011);
  EXPECT_TRUE(back.score.on_table);
  EXPECT_EQ(nlohmann::json::parse(b.stateJson())["next_hypothesis"], 9);
  EXPECT_EQ(back.score.seen_samples, 12);
  EXPECT_EQ(nlohmann::json::parse(b.stateJson())["recognitions"], j["recognitions"]);
  // A state file from before the view confirmed hypotheses has no seen_samples: it loads, unconfirmed.
  j["recognitions"][0]["details"].erase("seen_samples");
  std::ofstream(dir / "old.json") << j.dump(1);
  SceneTracker old(config, db);
  old.load(dir / "old.json");
  ASSERT_EQ(old.recognitions().size(), 1u);
  EXPECT_EQ(old.recognitions().front().score.seen_samples, 0);
  j["recognitions"][0]["model"] = "sofa";
  std::ofstream(dir / "bad.json") << j.dump(1);
  SceneTracker c(config, db);
  try {
    c.load(dir / "bad.json");
    ADD_FAILURE() << "a hypothesis of a model the database lacks was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("recognitions[0]: 'model' 'sofa' is not in the tracker's object database"),
              std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(c.recognitions().empty());
  fs::remove_all(dir);
}

// The state file written while the process is killed (SIGKILL) at each step of the atomic write
// (fault::Site::kWriteKill: opened, half written, written and synced, renamed): what is on disk is
// always one whole state, the old one until the rename and the new one after it, and it loads.
TEST(TrackerState, AKillAtEachStepOfASaveLeavesTheOldOrTheNewStateWhole) {
  const TrackerConfig config = apcConfig();
  const Frames f;
  SceneTracker a(config);
  f.feed(a, 0, 2);
  const fs::path dir = scratch("save_kill");
  const fs::path path = dir / "state.json";
  a.save(path);
  const std::string old_state = slurp(path);
  f.feed(a, 2, 3);
  const std::string new_state = a.stateJson() + "\n";
  ASSERT_NE(new_state, old_state);
  for (std::uint64_t step = 1; step <= 4; ++step) {
    SCOPED_TRACE(::testing::Message() << "killed at step " << step);
    std::ofstream(path, std::ios::binary) << old_state;
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      fault::failNth(fault::Site::kWriteKill, step);
      a.save(path);
      ::_exit(0);  // not reached when the kill fires
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the save was not killed at step " << step;
    EXPECT_EQ(slurp(path), step < 4 ? old_state : new_state);
    SceneTracker b(config);
    b.load(path);
    EXPECT_EQ(b.views(), step < 4 ? 2u : 3u);
  }
  // A full disk (the write fails): an error naming the file, the old state in place, no temporary left.
  std::ofstream(path, std::ios::binary) << old_state;
  fault::failNth(fault::Site::kFileWrite, 1);
  try {
    a.save(path);
    ADD_FAILURE() << "a failed write was not reported";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidFile);
    EXPECT_NE(std::string(e.what()).find("state.json.tmp: write failed (disk full?)"), std::string::npos) << e.what();
  }
  fault::clear();
  EXPECT_EQ(slurp(path), old_state);
  EXPECT_FALSE(fs::exists(dir / "state.json.tmp"));
  fs::remove_all(dir);
}

// ---- facet track, the command ------------------------------------------------------------------

struct CliRun {
  int status = 0;
  std::string output;
};

// The command (stdout and stderr together), its exit status; `env` is put before it (VAR=value ...).
CliRun facet(const std::string& args, const fs::path& log, const std::string& env = "") {
  const std::string cmd = fmt::format("env {} '{}' {} > '{}' 2>&1", env, FACET_CLI, args, log.string());
  const int rc = std::system(cmd.c_str());
  // Killed by a signal: 128 + its number, as the shell reports it.
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc), slurp(log)};
}

std::string trackArgs(const fs::path& seq, const fs::path& out, const std::string& more = "") {
  return fmt::format("track '{}' --config '{}' --depth-scale 0.0001 --out '{}' {}", seq.string(), kConfig.string(),
                     out.string(), more);
}

// Per view what result.json says was decided, for comparing two runs.
std::vector<std::string> decisions(const fs::path& result) {
  const nlohmann::json j = nlohmann::json::parse(slurp(result));
  std::vector<std::string> out;
  for (const auto& v : j["views"]) {
    if (v.contains("refused")) {
      out.push_back(fmt::format("{} {} refused", v["view"].dump(), v["label"].get<std::string>()));
      continue;
    }
    out.push_back(fmt::format("{} {} A {} V {} R {} O {} D {} {}", v["view"].dump(), v["label"].get<std::string>(),
                              v["added"].dump(), v["validated"].dump(), v["removed"].dump(), v["occluded"].dump(),
                              v["deletions"].dump(), v["world_faces_after"].dump()));
  }
  return out;
}

// The sequence run straight through, and the same run killed (SIGKILL, not asked) after view 6 and
// resumed from its state file: byte-identical final worlds, the same sets in every view.
TEST(TrackCommand, KilledAndResumedGivesTheSameWorldByteForByte) {
  const fs::path dir = scratch("kill");
  const CliRun straight =
      facet(trackArgs(kApc, dir / "straight", fmt::format("--state '{}'", (dir / "straight.state").string())),
            dir / "straight.log");
  ASSERT_EQ(straight.status, 0) << straight.output;
  EXPECT_NE(straight.output.find("median per view"), std::string::npos);

  // The killed run: its progress lines on a pipe, SIGKILL once view 6 is reported.
  int fd[2];
  ASSERT_EQ(::pipe(fd), 0);
  const std::string state = (dir / "killed.state").string(), out = (dir / "killed").string();
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(fd[1], 2);
    ::close(fd[0]);
    const std::string seq = kApc.string(), config = kConfig.string();
    ::execl(FACET_CLI, FACET_CLI, "track", seq.c_str(), "--config", config.c_str(), "--depth-scale", "0.0001", "--out",
            out.c_str(), "--state", state.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(fd[1]);
  std::string progress;
  char buf[256];
  while (progress.find("[6/15]") == std::string::npos) {
    const ssize_t n = ::read(fd[0], buf, sizeof buf);
    if (n <= 0) break;
    progress.append(buf, static_cast<std::size_t>(n));
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ::close(fd[0]);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run ended before it was killed:\n" << progress;
  ASSERT_NE(progress.find("[6/15]"), std::string::npos) << progress;
  EXPECT_FALSE(fs::exists(dir / "killed" / "world.json")) << "a killed run must not leave a final world";
  const nlohmann::json saved = nlohmann::json::parse(slurp(state));
  EXPECT_GE(saved["views"].get<int>(), 6);
  EXPECT_LT(saved["views"].get<int>(), 15);

  const CliRun resumed =
      facet(trackArgs(kApc, dir / "killed", fmt::format("--state '{}' --resume", state)), dir / "resumed.log");
  ASSERT_EQ(resumed.status, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("resumed from"), std::string::npos) << resumed.output;
  EXPECT_EQ(slurp(dir / "killed" / "world.json"), slurp(dir / "straight" / "world.json")) << "the final worlds differ";
  EXPECT_EQ(decisions(dir / "killed" / "result.json"), decisions(dir / "straight" / "result.json"));
  EXPECT_EQ(slurp(state), slurp(dir / "straight.state"));
  fs::remove_all(dir);
}

// A sequence folder with one thing wrong: the command names the file and the problem, exits 1, and
// leaves the previous good output as it was.
TEST(TrackCommand, BadSequencesAreRefusedNamingTheFileAndKeepThePreviousOutput) {
  const fs::path dir = scratch("bad");
  const fs::path out = dir / "out";
  const auto copyFrames = [&](const std::string& name, int frames) {
    const fs::path seq = dir / name;
    fs::create_directories(seq);
    fs::copy_file(kApc / "intrinsics.txt", seq / "intrinsics.txt");
    for (int k = 0; k < frames; ++k) {
      for (const char* kind : {"depth.png", "pose.txt"}) {
        const std::string f = fmt::format("frame-{:06}.{}", k, kind);
        fs::copy_file(kApc / f, seq / f);
      }
    }
    return seq;
  };
  const fs::path good = copyFrames("good", 2);
  ASSERT_EQ(facet(trackArgs(good, out), dir / "good.log").status, 0);
  const std::string result = slurp(out / "result.json"), world = slurp(out / "world.json");
  const auto refused = [&](const fs::path& seq, const std::string& expected, const std::string& more = "") {
    const CliRun r = facet(trackArgs(seq, out, more), dir / "bad.log");
    EXPECT_EQ(r.status, 1) << r.output;
    EXPECT_NE(r.output.find(expected), std::string::npos) << "expected '" << expected << "' in:\n" << r.output;
    EXPECT_EQ(r.output.find("unexpected"), std::string::npos) << r.output;
    EXPECT_EQ(slurp(out / "result.json"), result) << "a refused run wrote over the good result";
    EXPECT_EQ(slurp(out / "world.json"), world) << "a refused run wrote over the good world";
  };
  // A missing view: the pose is there, its depth image is not.
  const fs::path missing = copyFrames("missing", 3);
  fs::remove(missing / "frame-000001.depth.png");
  refused(missing, "frame-000001.pose.txt: has no depth image");
  // A pose that is not rigid.
  const fs::path bad_pose = copyFrames("bad_pose", 2);
  std::ofstream(bad_pose / "frame-000001.pose.txt") << "1 0 0 0\n0 2 0 0\n0 0 1 0\n0 0 0 1\n";
  refused(bad_pose, "frame-000001.pose.txt: pose T_world_cam is not a rigid transform");
  // A depth image of another size than the camera (the intrinsics are for 640 x 480).
  const fs::path small = copyFrames("small", 2);
  recon::DepthImage16 img;
  img.width = 320;
  img.height = 240;
  img.data.assign(320 * 240, 5000);
  recon::saveDepthPng(img, small / "frame-000001.depth.png");
  refused(small, "frame-000001.depth.png: the depth image is 320 x 240, the camera 640 x 480");
  // An unreadable depth image.
  const fs::path broken = copyFrames("broken", 2);
  std::ofstream(broken / "frame-000001.depth.png") << "not a png";
  refused(broken, "frame-000001.depth.png");
  // No frames at all.
  fs::create_directories(dir / "empty");
  refused(dir / "empty", "no frames");
  // A corrupt state file, and one from another configuration.
  std::ofstream(dir / "corrupt.state") << "{\"format\": \"facet-tracker-state\", \"version\": 1, \"conf";
  refused(good, "corrupt.state", fmt::format("--state '{}' --resume", (dir / "corrupt.state").string()));
  ASSERT_EQ(facet(trackArgs(good, dir / "other_out", fmt::format("--state '{}'", (dir / "paper.state").string())),
                  dir / "p.log")
                .status,
            0);
  refused(good, "'config.update.policy' differs",
          fmt::format("--policy aging --state '{}' --resume", (dir / "paper.state").string()));
  fs::remove_all(dir);
}

// A view the registration refuses is recorded and skipped (the world kept); a run resumed after it
// goes on at the right frame: the same records as a straight run.
TEST(TrackCommand, ARefusedViewIsSkippedAndResumeGoesOnAfterIt) {
  const fs::path dir = scratch("refused");
  const fs::path seq = dir / "seq";
  fs::create_directories(seq);
  fs::copy_file(kApc / "intrinsics.txt", seq / "intrinsics.txt");
  fs::copy_file(kApc / "frame-000000.depth.png", seq / "frame-000000.depth.png");
  fs::copy_file(kApc / "frame-000000.pose.txt", seq / "frame-000000.pose.txt");
  // Frame 1: frame 0's depth, reported 20 cm off (beyond the configuration's 80 mm bound).
  fs::copy_file(kApc / "frame-000000.depth.png", seq / "frame-000001.depth.png");
  Eigen::Isometry3d T = recon::loadPoseTxt(kApc / "frame-000000.pose.txt");
  T.translation() += Eigen::Vector3d(0.0, 0.2, 0.0);
  {
    std::ofstream pose(seq / "frame-000001.pose.txt");
    pose.precision(17);
    for (int r = 0; r < 4; ++r) pose << T(r, 0) << " " << T(r, 1) << " " << T(r, 2) << " " << T(r, 3) << "\n";
  }
  fs::copy_file(kApc / "frame-000001.depth.png", seq / "frame-000002.depth.png");
  fs::copy_file(kApc / "frame-000001.pose.txt", seq / "frame-000002.pose.txt");
  fs::copy_file(kApc / "frame-000002.depth.png", seq / "frame-000003.depth.png");
  fs::copy_file(kApc / "frame-000002.pose.txt", seq / "frame-000003.pose.txt");
  ASSERT_EQ(facet(trackArgs(seq, dir / "straight"), dir / "s.log").status, 0);
  const nlohmann::json straight = nlohmann::json::parse(slurp(dir / "straight" / "result.json"));
  ASSERT_EQ(straight["views"].size(), 4u);
  EXPECT_TRUE(straight["views"][1].contains("refused")) << straight["views"][1].dump();
  EXPECT_EQ(straight["views_refused"], 1);
  EXPECT_EQ(straight["views_integrated"], 3);
  // Stopped after the view past the refused one (--frames 0:3), resumed over all four: the state holds
  // two views, the records three; the run goes on at frame 3, not at frame 2 again.
  const std::string state = fmt::format("--state '{}'", (dir / "state.json").string());
  ASSERT_EQ(facet(trackArgs(seq, dir / "resumed", "--frames 0:3 " + state), dir / "a.log").status, 0);
  const CliRun resumed = facet(trackArgs(seq, dir / "resumed", state + " --resume"), dir / "b.log");
  ASSERT_EQ(resumed.status, 0) << resumed.output;
  EXPECT_EQ(decisions(dir / "resumed" / "result.json"), decisions(dir / "straight" / "result.json"));
  EXPECT_EQ(slurp(dir / "resumed" / "world.json"), slurp(dir / "straight" / "world.json"));
  fs::remove_all(dir);
}

// `facet track` killed (SIGKILL) at each step of one state write (view 3's, FACET_FAULT=write-kill),
// then resumed: the state file is always whole and the resumed run ends with the straight run's world
// byte for byte. A full disk at the final world's, result's or report's write (FACET_FAULT=file-write)
// fails the run naming the file, and the previous run's output stays as it was, every file of it.
TEST(TrackCommand, KilledAtEachStepOfAStateWriteResumesToTheSameWorld) {
  const fs::path dir = scratch("write_kill");
  const std::string frames = "--frames 0:5";
  ASSERT_EQ(facet(trackArgs(kApc, dir / "straight", frames), dir / "straight.log").status, 0);
  const std::string world = slurp(dir / "straight" / "world.json");
  for (int step = 1; step <= 4; ++step) {
    SCOPED_TRACE(::testing::Message() << "killed at step " << step);
    const std::string name = fmt::format("k{}.state", step);
    const fs::path state = dir / name, out = dir / fmt::format("k{}", step);
    // Writes of this state file are counted alone, four steps each: view 3's is the third write.
    const CliRun run =
        facet(fmt::format("{} --state '{}'", trackArgs(kApc, out, frames), state.string()), dir / "killed.log",
              fmt::format("FACET_FAULT=write-kill:{} FACET_FAULT_PATH={}", 8 + step, name));
    ASSERT_EQ(run.status, 128 + SIGKILL) << run.output;
    const nlohmann::json saved = nlohmann::json::parse(slurp(state));
    EXPECT_EQ(saved["views"].get<int>(), step < 4 ? 2 : 3);
    EXPECT_FALSE(fs::exists(out / "world.json")) << "a killed run must not leave a final world";
    const CliRun resumed = facet(trackArgs(kApc, out, fmt::format("{} --state '{}' --resume", frames, state.string())),
                                 dir / "resumed.log");
    ASSERT_EQ(resumed.status, 0) << resumed.output;
    EXPECT_EQ(slurp(out / "world.json"), world) << "the resumed world differs from the straight run's";
  }
  const std::string result = slurp(dir / "straight" / "result.json"), report = slurp(dir / "straight" / "report.html");
  for (const char* file : {"world.json", "result.json", "report.html"}) {
    SCOPED_TRACE(::testing::Message() << "a full disk at " << file);
    const CliRun full = facet(trackArgs(kApc, dir / "straight", frames), dir / "full.log",
                              fmt::format("FACET_FAULT=file-write:1 FACET_FAULT_PATH=/{}", file));
    EXPECT_EQ(full.status, 1) << full.output;
    EXPECT_NE(full.output.find(fmt::format("{}.tmp: write failed (disk full?)", file)), std::string::npos)
        << full.output;
    EXPECT_EQ(slurp(dir / "straight" / "world.json"), world) << "a failed run wrote over the good world";
    EXPECT_EQ(slurp(dir / "straight" / "result.json"), result) << "a failed run wrote over the good result";
    EXPECT_EQ(slurp(dir / "straight" / "report.html"), report) << "a failed run wrote over the good report";
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace facet
