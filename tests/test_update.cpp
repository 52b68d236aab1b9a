// World-model update and the tracker: the paper's validation scenarios (Figs. 1–3) on synthetic
// B-Reps, deletion policies, transactions, and a seeded property test. The parameter files:
// test_update_params.cpp.
#include <gtest/gtest.h>

#include <array>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <type_traits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/tracker/tracker.hpp"
#include "projection_scenes.hpp"
#include "test_util.hpp"

namespace facet::brep {
struct BRepTestAccess {
  static std::vector<HalfEdge>& halfedges(BRep& b) { return b.halfedges_; }
};
}  // namespace facet::brep

namespace facet {
namespace {

using brep::BRep;
using brep::FaceId;
using brep::FaceInput;
using brep::shapes::TableObject;
using facet::testing::lookAt;

TableObject box(double x, double y, double size, double height, std::optional<std::uint32_t> hyp = std::nullopt) {
  return {brep::Polygon2{brep::shapes::rectangle(size, size), {}}, height, x, y, 0.0, hyp};
}

// A view of a scene: the table (2 m × 1.6 m) with holes under the objects, and the objects; plus
// loose faces (an arm).
BRep view(const std::vector<TableObject>& objects, const std::vector<FaceInput>& extra = {},
          std::uint64_t support = 100) {
  auto faces = brep::shapes::tableScene(2.0, 1.6, objects);
  faces.insert(faces.end(), extra.begin(), extra.end());
  for (auto& f : faces) {
    f.support = support;
    f.hypothesis.reset();
  }
  return BRep::build(faces);
}

// An arm reaching in over the table: a floating L-shaped bar (8 faces, closed, not touching the table).
std::vector<FaceInput> arm() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0.05, -0.05, 0.15);
  return brep::shapes::prism(brep::Polygon2{brep::shapes::lShape(0.5, 0.3, 0.08), {}}, 0.06, T);
}

// With a known working surface, the world starts as the bare table; without, the first view seeds it.
TrackerConfig config(bool cpu = false, bool seed_table = true) {
  TrackerConfig c;
  c.projector.validation = true;
  c.projector.backend = cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
  if (!seed_table) return c;
  FaceInput table;
  table.working_surface = true;
  for (const auto& q : brep::shapes::rectangle(2.0, 1.6)) table.outer.emplace_back(q.x(), q.y(), 0.0);
  table.plane = brep::Plane{Eigen::Vector3d::UnitZ(), 0.0};
  c.working_surface = table;
  return c;
}

brep::ObjectDatabase database() {
  brep::ObjectDatabase db;
  db.add(brep::ObjectModel::fromBRep("cube10", BRep::build(brep::shapes::box({0.1, 0.1, 0.1}))));
  db.add(brep::ObjectModel::fromBRep("cube08", BRep::build(brep::shapes::box({0.08, 0.08, 0.08}))));
  return db;
}

scene::Hypothesis placed(std::uint32_t id, const std::string& model, double x, double y) {
  scene::Hypothesis h;
  h.id = id;
  h.model = model;
  h.T_world_model.translation() = Eigen::Vector3d(x, y, 0);
  return h;
}

// Faces of the world with a non-vertical normal near point c (the top of an object).
std::size_t facesNear(const BRep& b, const Eigen::Vector3d& c, double r) {
  std::size_t n = 0;
  for (const auto& f : b.faces()) n += (!f.working_surface && (f.centroid - c).norm() < r) ? 1 : 0;
  return n;
}

const brep::Face* tableOf(const BRep& b) {
  for (const auto& f : b.faces()) {
    if (f.working_surface) return &f;
  }
  return nullptr;
}

void expectValid(const BRep& b) {
  const auto v = b.validate();
  ASSERT_TRUE(v.empty()) << v.front().message;
}

class TrackerTest : public ::testing::Test {
 protected:
  Eigen::Isometry3d above = lookAt({0, 0, 1.0}, {0, 0, 0});
  Eigen::Isometry3d oblique = lookAt({0, -0.6, 0.7}, {0, 0, 0});
};

TEST_F(TrackerTest, UnwantedSignalIsRemovedByNeighbourClosureStoppingAtTheTable) {
  SceneTracker tracker(config());
  // View 1: an arm hides an object below it.
  const ViewReport r1 = tracker.integrate(view({}, arm()), above);
  EXPECT_EQ(r1.changes.added.size(), arm().size());
  const std::size_t with_arm = tracker.world().faces().size();
  EXPECT_EQ(with_arm, 1 + arm().size());
  expectValid(tracker.world());
  // View 2 from the same pose: the arm has left; the object it hid is seen.
  const ViewReport r2 = tracker.integrate(view({box(0.1, 0.05, 0.08, 0.06)}), above);
  expectValid(tracker.world());
  EXPECT_FALSE(r2.changes.removed.empty());
  EXPECT_EQ(facesNear(tracker.world(), {0.05, -0.05, 0.18}, 0.35), 5u)
      << "only the new object's 5 faces may remain near the arm";
  std::size_t closure = 0;
  for (const auto& d : r2.update.deleted) closure += d.rule == update::DeletionRule::kNeighbourClosure ? 1 : 0;
  EXPECT_GT(closure, 0u) << "the arm's hidden faces go by neighbour closure";
  ASSERT_NE(tableOf(tracker.world()), nullptr) << "the closure must stop at the table";
  // Merging only unites: the table under the new object is hidden, not gone, so no hole opens.
  EXPECT_EQ(tableOf(tracker.world())->holes.size(), 0u);
  EXPECT_EQ(r2.changes.added.size(), 5u);
}

TEST_F(TrackerTest, RemovedObjectTakesExactlyItsFacesByHypothesis) {
  SceneTracker tracker(config(false, false), database());  // the first view seeds the table, with 2 holes
  const std::vector<scene::Hypothesis> hyps{placed(1, "cube10", -0.2, 0.0), placed(2, "cube08", 0.2, 0.0)};
  tracker.integrate(view({box(-0.2, 0, 0.1, 0.1), box(0.2, 0, 0.08, 0.08)}), oblique, hyps);
  const std::size_t before = tracker.world().faces().size();
  EXPECT_EQ(before, 1u + 5u + 5u);
  const ViewReport r = tracker.integrate(view({box(0.2, 0, 0.08, 0.08)}), oblique, hyps);
  expectValid(tracker.world());
  EXPECT_EQ(facesNear(tracker.world(), {-0.2, 0, 0.05}, 0.1), 0u) << "every face of object 1 goes, hidden ones too";
  EXPECT_EQ(facesNear(tracker.world(), {0.2, 0, 0.04}, 0.1), 5u) << "object 2 is untouched";
  std::size_t by_hypothesis = 0;
  for (const auto& d : r.update.deleted) by_hypothesis += d.rule == update::DeletionRule::kHypothesis ? 1 : 0;
  EXPECT_EQ(by_hypothesis, 5u);
  EXPECT_EQ(r.update.dropped_hypotheses, std::vector<std::uint32_t>{1});
  EXPECT_EQ(tableOf(tracker.world())->holes.size(), 1u) << "the gap left by object 1 closes";
}

TEST_F(TrackerTest, OccludedThenRemoved) {
  SceneTracker tracker(config());
  const Eigen::Isometry3d front = lookAt({0, -0.8, 0.35}, {0, 0, 0.05});
  tracker.integrate(view({box(0, 0.1, 0.06, 0.06)}), above);
  ASSERT_EQ(facesNear(tracker.world(), {0, 0.1, 0.03}, 0.06), 5u);
  // Two tall objects put in front of object 1, which is taken away; the view from the front is blocked.
  const std::vector<TableObject> walls{box(-0.07, -0.15, 0.15, 0.3), box(0.07, -0.28, 0.15, 0.3)};
  const ViewReport r2 = tracker.integrate(view(walls), front);
  expectValid(tracker.world());
  EXPECT_EQ(facesNear(tracker.world(), {0, 0.1, 0.03}, 0.06), 5u) << "occluded: kept";
  EXPECT_GE(r2.changes.added.size(), 6u);
  // From above, object 1's place is seen: removed.
  const ViewReport r3 = tracker.integrate(view(walls), above);
  expectValid(tracker.world());
  EXPECT_EQ(facesNear(tracker.world(), {0, 0.1, 0.03}, 0.06), 0u);
  EXPECT_FALSE(r3.changes.removed.empty());
}

TEST_F(TrackerTest, AddedThenValidatedMergesWithoutDuplicates) {
  SceneTracker tracker(config());
  const BRep v = view({box(0, 0, 0.1, 0.1)});
  tracker.integrate(v, oblique);
  const std::size_t faces = tracker.world().faces().size();
  const auto top_support = [&] {
    for (const auto& f : tracker.world().faces()) {
      if (!f.working_surface && f.plane.normal.z() > 0.99) return f.support;
    }
    return std::uint64_t{0};
  };
  const std::uint64_t s1 = top_support();
  const ViewReport r = tracker.integrate(v, oblique);
  expectValid(tracker.world());
  EXPECT_EQ(tracker.world().faces().size(), faces);
  EXPECT_TRUE(r.changes.added.empty());
  EXPECT_GT(top_support(), s1);
  // Adjacency survives the merge: the top still neighbours its four walls.
  for (const auto& f : tracker.world().faces()) {
    if (!f.working_surface && f.plane.normal.z() > 0.99) {
      EXPECT_EQ(tracker.world().neighbors(f.id).size(), 4u);
    }
  }
}

TEST_F(TrackerTest, FailedUpdateLeavesTheWorldBitIdentical) {
  SceneTracker tracker(config());
  tracker.integrate(view({box(0, 0, 0.1, 0.1)}), oblique);
  const std::string before = brep::toJson(tracker.world());
  Eigen::Isometry3d bad = oblique;
  bad.linear() *= 1.1;
  EXPECT_THROW(tracker.integrate(view({}), bad), Error);
  EXPECT_EQ(brep::toJson(tracker.world()), before);
  BRep corrupt = view({});
  brep::BRepTestAccess::halfedges(corrupt)[0].twin = 3;
  try {
    tracker.integrate(corrupt, oblique);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("current B-Rep is invalid"), std::string::npos) << e.what();
  }
  EXPECT_EQ(brep::toJson(tracker.world()), before);
  EXPECT_THROW(tracker.integrate(view({}), oblique, {placed(9, "no-such-model", 0, 0)}), Error);
  EXPECT_EQ(brep::toJson(tracker.world()), before);
  EXPECT_EQ(tracker.views(), 1u);
  tracker.integrate(view({box(0, 0, 0.1, 0.1)}), oblique);  // the next good view works
  EXPECT_EQ(tracker.views(), 2u);
}

TEST_F(TrackerTest, DeletionPolicies) {
  const BRep v1 = view({box(0, 0, 0.1, 0.1)});
  const BRep v2 = view({});
  auto run = [&](update::DeletionPolicy p, int views) {
    TrackerConfig c = config();
    c.update.policy = p;
    c.update.aging_views = 2;
    SceneTracker t(c);
    t.integrate(v1, oblique);
    for (int i = 0; i < views; ++i) t.integrate(v2, oblique);
    return facesNear(t.world(), {0, 0, 0.05}, 0.1);
  };
  EXPECT_EQ(run(update::DeletionPolicy::kPaper, 1), 0u);
  // From the oblique pose R is the top and the front wall; the side and back walls were not visible.
  EXPECT_EQ(run(update::DeletionPolicy::kRemovedOnly, 1), 3u);
  EXPECT_EQ(run(update::DeletionPolicy::kRings, 1), 0u);
  EXPECT_EQ(run(update::DeletionPolicy::kAging, 1), 5u);  // not yet
  EXPECT_EQ(run(update::DeletionPolicy::kAging, 2), 3u);  // R gone after 2 views; hidden walls stay
  EXPECT_THROW((void)update::deletionPolicyFromString("sometimes"), Error);
}

TEST_F(TrackerTest, SaveAndLoadRoundTrip) {
  SceneTracker tracker(config());
  tracker.integrate(view({box(0, 0, 0.1, 0.1)}), oblique);
  const auto path = std::filesystem::temp_directory_path() / "facet_tracker_world.json";
  tracker.save(path);
  SceneTracker other(config());
  other.load(path);
  EXPECT_EQ(brep::toJson(other.world()), brep::toJson(tracker.world()));
  std::filesystem::remove(path);
}

// A process killed at random moments while it saves the world in a loop: the file on disk always
// loads and is the old or the new model, never a mix.
TEST_F(TrackerTest, SaveSurvivesKillAtRandomMoments) {
  const auto path = std::filesystem::temp_directory_path() / fmt::format("facet_kill_{}.json", ::getpid());
  const BRep a = view({box(0, 0, 0.1, 0.1)});
  const BRep b = view({box(0.2, 0.1, 0.08, 0.05), box(-0.3, 0, 0.1, 0.2)});
  const std::string ja = brep::toJson(a), jb = brep::toJson(b);
  brep::save(a, path);
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      for (int i = 0;; ++i) brep::save(i % 2 ? a : b, path);
    }
    ::usleep(static_cast<useconds_t>(200 + rng() % 3000));
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    const std::string now = brep::toJson(brep::load(path));
    ASSERT_TRUE(now == ja || now == jb) << "trial " << trial << ": the file is neither model";
  }
  std::filesystem::remove(path);
  std::filesystem::remove(path.string() + ".tmp");
}

// The hypotheses file: what is saved loads back the same; a bad entry names the file, entry and field.
TEST(HypothesesFile, RoundTripsAndNamesTheBadField) {
  const auto dir = std::filesystem::temp_directory_path() / fmt::format("facet_hyp_{}", ::getpid());
  std::filesystem::create_directories(dir);
  scene::Hypothesis h;
  h.id = 7;
  h.model = "box_tall";
  h.T_world_model = Eigen::Translation3d(0.1, -0.2, 0.03) * Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ());
  scene::saveHypotheses({h}, dir / "h.json");
  const auto back = scene::loadHypotheses(dir / "h.json");
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].id, 7u);
  EXPECT_EQ(back[0].model, "box_tall");
  EXPECT_TRUE(back[0].T_world_model.isApprox(h.T_world_model, 1e-15));
  std::ofstream(dir / "bad.json")
      << R"([{"id": -1, "model": "a", "T_world_model": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}])";
  const std::string msg = facet::testing::errorOf([&] { scene::loadHypotheses(dir / "bad.json"); });
  EXPECT_NE(msg.find("hypothesis #0: id"), std::string::npos) << msg;
  // A score, as older files and recognisers give it, is read past (no rule uses it) and not written.
  std::ofstream(dir / "scored.json")
      << R"([{"id": 3, "model": "a", "score": 0.9, "T_world_model": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}])";
  const auto scored = scene::loadHypotheses(dir / "scored.json");
  ASSERT_EQ(scored.size(), 1u);
  EXPECT_EQ(scored[0].id, 3u);
  EXPECT_EQ(scene::hypothesesToJson(scored).find("score"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// What `facet recognize` writes (recog::recognitionsToJson): the same entries with a score object and
// more keys, which the update reads past; a score that is neither a number nor an object is refused.
TEST(HypothesesFile, ReadsPastTheRecognisersExtraKeys) {
  const auto dir = std::filesystem::temp_directory_path() / fmt::format("facet_hyp_extra_{}", ::getpid());
  std::filesystem::create_directories(dir);
  const char* pose = R"([[1,0,0,0.1],[0,1,0,0],[0,0,1,0],[0,0,0,1]])";
  std::ofstream(dir / "recognized.json") << fmt::format(
      R"([{{"id": 1, "model": "carton", "T_world_model": {0}, "score": 0.8, "views": 2, "explained_faces": [3, 5],
           "details": {{"coverage": 0.8, "rms_m": 0.002, "on_table": true, "see_through": -1}}}},
          {{"id": 2, "model": "cube_60", "T_world_model": {0}, "score": {{"coverage": 0.5, "violation": 0.0}}}}])",
      pose);
  const auto read = scene::loadHypotheses(dir / "recognized.json");
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read[0].model, "carton");
  EXPECT_EQ(read[1].id, 2u);
  EXPECT_NEAR(read[1].T_world_model.translation().x(), 0.1, 1e-15);
  std::ofstream(dir / "bad_score.json") << fmt::format(
      R"([{{"id": 1, "model": "a", "T_world_model": {}, "score": "high"}}])", pose);
  const std::string msg = facet::testing::errorOf([&] { scene::loadHypotheses(dir / "bad_score.json"); });
  EXPECT_NE(msg.find("hypothesis #0: 'score' must be a number or an object of numbers"), std::string::npos) << msg;
  std::ofstream(dir / "bad_score_object.json")
      << fmt::format(R"([{{"id": 1, "model": "a", "T_world_model": {}, "score": {{"coverage": "high"}}}}])", pose);
  EXPECT_THROW(scene::loadHypotheses(dir / "bad_score_object.json"), Error);
  std::filesystem::remove_all(dir);
}

// Seeded property test: random sequences of add / remove / move / occlude seen from random poses.
// After every view the world is valid, and every deleted face is in R or reachable from R through
// neighbours that are neither the table nor validated in that view (the closure rule).
TEST(TrackerProperty, RandomSequencesKeepTheWorldValidAndDeleteOnlyByTheRules) {
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> u(-1, 1);
  TrackerConfig c = config(true);
  // A quarter-size N10: fast on the CPU.
  c.sensor.camera = sensor::StereoCamera::rectified(
      {.width = 188, .height = 120, .fx = 150.0, .fy = 150.0, .cx = 93.5, .cy = 59.5}, c.sensor.camera.baseline_m());
  c.sensor.limits.min_face_pixels = 4;
  c.change.phi.seen_pixels_min = 4;
  c.update.closure_gap_m = 0.0;  // the check below re-derives the closure over shared edges
#ifdef FACET_SANITIZED
  const int sequences = 200;  // ASan + UBSan run this ~10x slower; the release build runs all 1,000
#else
  const int sequences = 1000;
#endif
  for (int s = 0; s < sequences; ++s) {
    SceneTracker tracker(c);
    std::vector<TableObject> objects;
    for (int step = 0; step < 3; ++step) {
      const int action = static_cast<int>((u(rng) + 1) * 2);  // 0 add, 1 remove, 2 move, 3 occlude
      if (action == 0 || objects.empty()) {
        objects.push_back(box(0.4 * u(rng), 0.3 * u(rng), 0.06 + 0.03 * u(rng), 0.05 + 0.03 * u(rng)));
      } else if (action == 1) {
        objects.erase(objects.begin() + static_cast<long>(rng() % objects.size()));
      } else if (action == 2) {
        auto& o = objects[rng() % objects.size()];
        o.x_m += 0.05 * u(rng);
        o.y_m += 0.05 * u(rng);
      }
      // Keep objects apart (the scene builder needs disjoint footprints).
      std::vector<TableObject> apart;
      for (const auto& o : objects) {
        const bool clear = std::all_of(apart.begin(), apart.end(), [&](const TableObject& p) {
          return std::abs(p.x_m - o.x_m) > 0.12 || std::abs(p.y_m - o.y_m) > 0.12;
        });
        if (clear) apart.push_back(o);
      }
      objects = apart;
      std::vector<FaceInput> extra;
      if (action == 3)
        extra.push_back(FaceInput{std::nullopt,
                                  {{-0.2, -0.2, 0.4}, {0.2, -0.2, 0.4}, {0.2, 0.2, 0.4}, {-0.2, 0.2, 0.4}},
                                  {},
                                  brep::Plane{Eigen::Vector3d::UnitZ(), 0.4},
                                  0,
                                  false,
                                  std::nullopt});
      const Eigen::Vector3d eye(0.5 * u(rng), 0.5 * u(rng), 0.7 + 0.2 * u(rng));
      const BRep before = tracker.world();
      const ViewReport r = tracker.integrate(view(objects, extra), lookAt(eye, {0.1 * u(rng), 0.1 * u(rng), 0}));
      const auto violations = tracker.world().validate();
      ASSERT_TRUE(violations.empty()) << "sequence " << s << " step " << step << ": " << violations.front().message;
      // Independent check of the deletions against R and the closure.
      std::set<FaceId> removed(r.changes.removed.begin(), r.changes.removed.end());
      std::set<FaceId> validated(r.changes.validated.begin(), r.changes.validated.end());
      std::set<FaceId> reach(removed);
      std::vector<FaceId> stack(removed.begin(), removed.end());
      while (!stack.empty()) {
        const FaceId f = stack.back();
        stack.pop_back();
        for (FaceId g : before.neighbors(f)) {
          if (before.face(g).working_surface || validated.contains(g) || reach.contains(g)) continue;
          reach.insert(g);
          stack.push_back(g);
        }
      }
      for (const auto& d : r.update.deleted) {
        if (d.rule == update::DeletionRule::kMerged) continue;
        ASSERT_TRUE(reach.contains(d.face)) << "sequence " << s << ": face " << d.face << " deleted by "
                                            << update::toString(d.rule) << " without a rule";
        ASSERT_FALSE(before.face(d.face).working_surface);
      }
    }
  }
}

// The update of `world` by a view that removed `removed` and showed nothing else, without hypotheses.
update::UpdateResult updateRemoving(const BRep& world, std::vector<FaceId> removed) {
  change::ChangeSet changes;
  changes.removed = std::move(removed);
  const BRep current;
  const std::vector<scene::Hypothesis> none;
  const brep::ObjectDatabase db;
  update::UpdateInputs in{current, changes, none, db, {}, 0.0};
  std::map<FaceId, update::FaceHistory> history;
  return update::updateWorld(world, in, history);
}

// S: a superseded face leaves the world (rule "superseded", whatever the policy) and the added faces
// that replace it come in; the world stays valid. Not superseded, the same face stays.
TEST(DeletionSuperseded, ASupersededFaceIsReplacedByTheAddedFaces) {
  auto square = [](double x0, double y0, double x1, double y1, double z) {
    FaceInput f;
    f.outer = {{x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}};
    return f;
  };
  std::vector<FaceInput> w = brep::shapes::tableScene(2.0, 1.6, {});
  w.push_back(square(-0.05, -0.05, 0.05, 0.05, 0.3));
  const BRep world = BRep::build(w);
  std::vector<FaceInput> c = {square(-0.05, -0.05, 0.05, 0.0, 0.3), square(-0.05, 0.0, 0.05, 0.05, 0.3)};
  for (std::size_t i = 0; i < c.size(); ++i) c[i].id = static_cast<FaceId>(i + 1);
  const BRep current = BRep::build(c);
  const FaceId plate = world.faces().back().id;
  const std::vector<scene::Hypothesis> none;
  const brep::ObjectDatabase db;
  for (const auto policy : {update::DeletionPolicy::kPaper, update::DeletionPolicy::kRemovedOnly}) {
    change::ChangeSet changes;
    changes.validated = {plate};
    changes.added = {1, 2};
    changes.superseded = {plate};
    update::UpdateParams params;
    params.policy = policy;
    std::map<FaceId, update::FaceHistory> history;
    const update::UpdateResult r = update::updateWorld(world, {current, changes, none, db, params, 1.0}, history);
    ASSERT_EQ(r.report.deleted.size(), 1u);
    EXPECT_EQ(r.report.deleted[0].face, plate);
    EXPECT_EQ(r.report.deleted[0].rule, update::DeletionRule::kSuperseded);
    EXPECT_STREQ(update::toString(r.report.deleted[0].rule), "superseded");
    EXPECT_EQ(r.report.inserted.size(), 2u);
    EXPECT_EQ(r.world.faces().size(), world.faces().size() + 1);
    EXPECT_TRUE(r.world.validate().empty());

    changes.superseded.clear();
    changes.added.clear();
    const update::UpdateResult kept = update::updateWorld(world, {current, changes, none, db, params, 1.0}, history);
    EXPECT_TRUE(kept.report.deleted.empty());
    EXPECT_NE(kept.world.findFace(plate), brep::kInvalid);
  }
}

// The neighbour closure does not cross a concave crease. A flat box is removed beside a
// tall box 1 mm away, whose wall facing it the views saw only above the flat box's top: the two
// meet concavely across the 5 mm closure gap, like an L-block's inner crease. Without hypotheses
// and with nothing validated, the flat box goes whole (around its convex rims) and the tall one stays.
TEST(DeletionClosure, StopsAtAConcaveCreaseToATouchingObject) {
  std::vector<FaceInput> faces = brep::shapes::tableScene(2.0, 1.6, {});
  Eigen::Isometry3d T_flat = Eigen::Isometry3d::Identity();
  for (auto f : brep::shapes::box({0.10, 0.10, 0.04}, T_flat, false)) faces.push_back(f);  // x in [-0.05, 0.05]
  Eigen::Isometry3d T_tall = Eigen::Isometry3d::Identity();
  T_tall.translation() = Eigen::Vector3d(0.081, 0.0, 0.0);  // x in [0.051, 0.111]
  for (auto f : brep::shapes::box({0.06, 0.06, 0.16}, T_tall, false)) {
    const Eigen::Vector3d n = brep::newellNormal(f.outer).normalized();
    if (n.x() < -0.9) {  // the wall facing the flat box: seen above its top only
      for (auto& p : f.outer) p.z() = std::max(p.z(), 0.04);
    }
    faces.push_back(f);
  }
  for (std::size_t i = 0; i < faces.size(); ++i) faces[i].id = static_cast<FaceId>(i);
  const BRep world = BRep::build(faces);
  // Faces 1..5 the flat box (4 walls, then the top), 6..10 the tall one.
  auto idOfFace = [&](std::size_t first, const Eigen::Vector3d& normal) {
    for (std::size_t i = first; i < first + 5; ++i) {
      if (world.face(static_cast<FaceId>(i)).plane.normal.dot(normal) > 0.99) return static_cast<FaceId>(i);
    }
    return brep::kNoFace;
  };
  const FaceId flat_top = idOfFace(1, Eigen::Vector3d::UnitZ()), flat_front = idOfFace(1, -Eigen::Vector3d::UnitY());
  const FaceId tall_wall = idOfFace(6, -Eigen::Vector3d::UnitX());
  ASSERT_NE(tall_wall, brep::kNoFace);
  EXPECT_EQ(update::junctionBetween(world, flat_top, tall_wall, 0.005), update::Junction::kConcave);
  EXPECT_EQ(update::junctionBetween(world, flat_top, flat_front, 0.005), update::Junction::kConvex);
  EXPECT_FALSE(update::junctionBetween(world, flat_front, idOfFace(6, Eigen::Vector3d::UnitX()), 0.005).has_value());
  // The tall box's side walls end 1 mm from the flat box's top edge: a touch at a point, no crease.
  EXPECT_EQ(update::junctionBetween(world, flat_top, idOfFace(6, Eigen::Vector3d::UnitY()), 0.005),
            update::Junction::kPoint);

  const update::UpdateResult r = updateRemoving(world, {flat_top, flat_front});
  for (FaceId f = 1; f <= 5; ++f) EXPECT_EQ(r.world.findFace(f), brep::kInvalid) << "flat box face " << f << " stays";
  for (FaceId f = 6; f <= 10; ++f)
    EXPECT_NE(r.world.findFace(f), brep::kInvalid) << "tall box face " << f << " deleted";
  expectValid(r.world);
}

// A frame (a square ring) as the reconstruction leaves it: the top a face with a hole, each wall its
// own face with its own vertices 1 mm from the top's borders. The inner walls meet the top only
// along the hole's border; the closure must find that contact as it finds the outer walls' (it used
// to look at outer boundaries only and left the inner walls of every removed ring in the world).
TEST(DeletionClosure, CrossesFromATopIntoTheInnerWallsAlongItsHolesBorder) {
  std::vector<FaceInput> faces = brep::shapes::tableScene(2.0, 1.6, {});
  const double a = 0.06, b = 0.03, h = 0.04, gap = 0.001;  // outer and inner half-widths, height
  FaceInput top;
  top.outer = {{-a, -a, h}, {a, -a, h}, {a, a, h}, {-a, a, h}};
  top.holes = {{{-b, -b, h}, {-b, b, h}, {b, b, h}, {b, -b, h}}};
  faces.push_back(top);
  // A vertical wall from (x0, y0) to (x1, y1), from just above the table to just below the top.
  auto wall = [&](double x0, double y0, double x1, double y1) {
    FaceInput w;
    w.outer = {{x0, y0, gap}, {x1, y1, gap}, {x1, y1, h - gap}, {x0, y0, h - gap}};
    return w;
  };
  for (const auto& [x0, y0, x1, y1] : std::vector<std::array<double, 4>>{{-a, -a, a, -a},
                                                                         {a, -a, a, a},
                                                                         {a, a, -a, a},
                                                                         {-a, a, -a, -a},  // outer, facing out
                                                                         {-b, -b, -b, b},
                                                                         {-b, b, b, b},
                                                                         {b, b, b, -b},
                                                                         {b, -b, -b, -b}}) {  // inner, facing the hole
    faces.push_back(wall(x0, y0, x1, y1));
  }
  for (std::size_t i = 0; i < faces.size(); ++i) faces[i].id = static_cast<FaceId>(i);
  const BRep world = BRep::build(faces);
  const FaceId top_id = 1;
  for (FaceId w = 2; w <= 9; ++w) {
    EXPECT_EQ(update::junctionBetween(world, top_id, w, 0.005), update::Junction::kConvex) << "wall " << w;
  }
  EXPECT_EQ(world.face(6).plane.normal.dot(Eigen::Vector3d::UnitX()) > 0.99, true) << "inner walls face the hole";

  const update::UpdateResult r = updateRemoving(world, {top_id});
  for (FaceId f = 1; f <= 9; ++f) EXPECT_EQ(r.world.findFace(f), brep::kInvalid) << "frame face " << f << " stays";
  EXPECT_NE(r.world.findFace(0), brep::kInvalid) << "the table stays";
  expectValid(r.world);
}

// D_C, companions: an arm's bar and the loose pieces the reconstruction cut off it come into the world
// in one view. A later view looks at a floating piece and measures nothing there; the view after sees
// through the bar. The piece goes with the bar (by the earlier view's evidence: no view now looks at
// it); a piece a view validated in between, one beyond companion_reach_m, one standing on the table,
// one nobody looked at and one meeting a piece that stays all stay.
TEST(DeletionCompanions, APieceInsertedWithARemovedArmAndMeasuredNowhereGoesWithIt) {
  const std::vector<scene::Hypothesis> none;
  const brep::ObjectDatabase db;
  std::map<FaceId, update::FaceHistory> history;
  BRep world = BRep::build(brep::shapes::tableScene(2.0, 1.6, {}));
  // A vertical rectangle facing -y, 6 cm wide, from height z0 to z1, centred at x.
  auto piece = [](double x, double z0, double z1) {
    FaceInput f;
    f.outer = {{x - 0.03, 0.0, z0}, {x + 0.03, 0.0, z0}, {x + 0.03, 0.0, z1}, {x - 0.03, 0.0, z1}};
    return f;
  };
  Eigen::Isometry3d T_bar = Eigen::Isometry3d::Identity();
  T_bar.translation() = Eigen::Vector3d(0.0, 0.09, 0.15);  // a 20 x 6 x 6 cm bar floating 15 cm up
  std::vector<FaceInput> seen = brep::shapes::box({0.2, 0.06, 0.06}, T_bar);
  // Each within 7 cm of the bar but the far one: floating, confirmed, far, grounded, unseen, and one
  // on top of the confirmed piece (they share an edge).
  for (const auto& [x, z0, z1] : std::vector<std::array<double, 3>>{{-0.16, 0.16, 0.2},
                                                                    {0.16, 0.16, 0.2},
                                                                    {0.45, 0.16, 0.2},
                                                                    {0.0, 0.0, 0.12},
                                                                    {-0.05, 0.25, 0.29},
                                                                    {0.16, 0.2, 0.24}}) {
    seen.push_back(piece(x, z0, z1));
  }
  for (std::size_t i = 0; i < seen.size(); ++i) seen[i].id = static_cast<FaceId>(i);
  const BRep view1 = BRep::build(seen);
  change::ChangeSet changes;
  for (const auto& g : view1.faces()) changes.added.push_back(g.id);
  world = update::updateWorld(world, {view1, changes, none, db, {}, 1.0}, history).world;
  ASSERT_EQ(world.faces().size(), 1 + seen.size());
  // The world's faces by where they lie.
  auto near = [&](const Eigen::Vector3d& c) {
    for (const auto& f : world.faces()) {
      if ((f.centroid - c).norm() < 0.01) return f.id;
    }
    return brep::kNoFace;
  };
  const FaceId floating = near({-0.16, 0, 0.18}), confirmed = near({0.16, 0, 0.18}), far = near({0.45, 0, 0.18}),
               grounded = near({0, 0, 0.06}), unseen = near({-0.05, 0, 0.27}), attached = near({0.16, 0, 0.22});
  for (FaceId f : {floating, confirmed, far, grounded, unseen, attached}) ASSERT_NE(f, brep::kNoFace);
  EXPECT_EQ(update::junctionBetween(world, confirmed, attached, 0.005), update::Junction::kFlat);
  std::vector<FaceId> bar;
  for (const auto& f : world.faces()) {
    if (!f.working_surface && std::abs(f.centroid.y() - 0.09) < 0.031 && std::abs(f.centroid.z() - 0.18) < 0.031)
      bar.push_back(f.id);
  }
  ASSERT_EQ(bar.size(), 6u);
  // Evidence for the world's faces: `nothing` looked at and measured nothing, `there` measured at depth.
  auto evidence = [&](const std::vector<FaceId>& nothing, const std::vector<FaceId>& there) {
    change::ChangeSet c;
    for (const auto& f : world.faces()) {
      change::WorldEvidence e;
      e.id = f.id;
      if (std::find(nothing.begin(), nothing.end(), f.id) != nothing.end()) {
        e.measurable = e.missing = 600;
        e.nothing_measured = true;  // what the classifier sets from these counts
      }
      if (std::find(there.begin(), there.end(), f.id) != there.end()) {
        e.measurable = e.same = 600;
        e.present = true;
      }
      c.world.push_back(e);
    }
    c.validated = there;
    return c;
  };
  const BRep nothing_new;
  // View 2: nothing measured at the pieces (the confirmed one is measured); the bar is not looked at.
  changes = evidence({floating, far, grounded, attached}, {confirmed});
  update::UpdateResult r = update::updateWorld(world, {nothing_new, changes, none, db, {}, 2.0}, history);
  EXPECT_TRUE(r.report.deleted.empty()) << "nothing was removed yet, so no piece is anyone's companion";
  world = std::move(r.world);
  // View 3: the bar is seen through; nobody looks at the pieces now, the confirmed one shows nothing.
  changes = evidence({confirmed}, {});
  changes.removed = bar;
  r = update::updateWorld(world, {nothing_new, changes, none, db, {}, 3.0}, history);
  expectValid(r.world);
  std::map<FaceId, update::DeletionRule> rule;
  for (const auto& d : r.report.deleted) rule[d.face] = d.rule;
  for (FaceId f : bar) EXPECT_TRUE(rule.contains(f)) << "bar face " << f << " stays";
  ASSERT_TRUE(rule.contains(floating)) << "the floating piece stays";
  EXPECT_EQ(rule.at(floating), update::DeletionRule::kCompanion);
  EXPECT_FALSE(rule.contains(confirmed)) << "a piece a view validated is there";
  EXPECT_FALSE(rule.contains(far)) << "a piece beyond companion_reach_m is not the bar's";
  EXPECT_FALSE(rule.contains(grounded)) << "a piece standing on the table is not a companion";
  EXPECT_FALSE(rule.contains(unseen)) << "a piece no view looked at is not judged";
  EXPECT_FALSE(rule.contains(attached)) << "a piece meeting one that stays is part of what stays";
  // Off: the same update deletes the bar alone.
  update::UpdateParams off;
  off.companion_reach_m = 0.0;
  std::map<FaceId, update::FaceHistory> kept = history;
  EXPECT_EQ(update::updateWorld(world, {nothing_new, changes, none, db, off, 3.0}, kept).report.deleted.size(),
            bar.size());
}

// The strings reports and files print for the deletion rules.
TEST(DeletionRule, PrintsThePapersNames) {
  using update::DeletionRule;
  const std::vector<std::pair<DeletionRule, std::string>> names{{DeletionRule::kRemoved, "R"},
                                                                {DeletionRule::kHypothesis, "D_H0"},
                                                                {DeletionRule::kHypothesisNeighbour, "D_H1"},
                                                                {DeletionRule::kNeighbourClosure, "D_Hbar"},
                                                                {DeletionRule::kRing, "ring"},
                                                                {DeletionRule::kAging, "aging"},
                                                                {DeletionRule::kCompanion, "D_C"},
                                                                {DeletionRule::kMerged, "merged"}};
  for (const auto& [rule, name] : names) EXPECT_EQ(update::toString(rule), name);
  ViewReport r;
  r.update.deleted.push_back({7, DeletionRule::kNeighbourClosure, std::nullopt});
  EXPECT_EQ(r.toJson()["deleted"][0]["rule"], "D_Hbar");
}

// updateWorld on its own: the history changes on success only, also when the step fails after the
// deletions were planned (here: a partner that is not in C).
TEST(UpdateWorld, HistoryChangesOnSuccessOnly) {
  const BRep world = view({box(0, 0, 0.1, 0.1)});
  const BRep current = view({});
  const brep::ObjectDatabase db;
  FaceId table = brep::kNoFace, object = brep::kNoFace;
  for (const auto& f : world.faces()) (f.working_surface ? table : object) = f.id;
  change::ChangeSet changes;
  changes.validated = {table};
  changes.removed = {object};
  update::UpdateParams params;
  params.policy = update::DeletionPolicy::kAging;
  std::map<FaceId, update::FaceHistory> history;
  const update::UpdateResult r = update::updateWorld(
      world,
      {.current = current, .changes = changes, .hypotheses = {}, .database = db, .params = params, .time_s = 2.0},
      history);
  EXPECT_EQ(r.world.faces().size(), world.faces().size()) << "one view in R is not enough to age out";
  ASSERT_EQ(history.size(), 2u);
  EXPECT_EQ(history.at(object).missed_views, 1u);
  EXPECT_EQ(history.at(table).last_validated_time_s, 2.0);
  changes.partners = {{table, {999}}};
  EXPECT_THROW(
      (void)update::updateWorld(
          world,
          {.current = current, .changes = changes, .hypotheses = {}, .database = db, .params = params, .time_s = 3.0},
          history),
      Error);
  EXPECT_EQ(history.at(object).missed_views, 1u) << "a failed update must leave the history as it was";
  EXPECT_EQ(history.at(table).last_validated_time_s, 2.0);
}

}  // namespace
}  // namespace facet
