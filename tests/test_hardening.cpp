// Hardening: injected faults in the GPU layer and the reconstruction, no Vulkan device at all, and the
// inputs the fuzzers found or target (each one a regression test; see docs/bad_inputs.md).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include "facet/brep/io.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/calib/hand_eye_io.hpp"
#include "facet/core/error.hpp"
#include "facet/core/fault.hpp"
#include "facet/recon/io.hpp"
#include "facet/recon/synthetic.hpp"
#include "facet/sim/scenario.hpp"
#include "facet/tracker/tracker.hpp"
#include "projection_scenes.hpp"
#include "test_util.hpp"

namespace facet {
namespace {

using brep::BRep;
using facet::testing::errorOf;
using facet::testing::lookAt;
using ::testing::HasSubstr;

brep::FaceInput tableInput() {
  brep::FaceInput table;
  table.working_surface = true;
  for (const auto& q : brep::shapes::rectangle(1.0, 1.0)) table.outer.emplace_back(q.x(), q.y(), 0.0);
  table.plane = brep::Plane{Eigen::Vector3d::UnitZ(), 0.0};
  return table;
}

TrackerConfig trackerConfig() {
  TrackerConfig c;
  c.projector.validation = true;
  c.working_surface = tableInput();
  return c;
}

const Eigen::Isometry3d kOblique = lookAt({0, -0.6, 0.7}, {0, 0, 0});

struct FaultTest : ::testing::Test {
  void TearDown() override { fault::clear(); }
};

// A fault at `site` during the view from `current`: integrate throws naming it, the world and the
// view count stay exactly as they were, and the same view then goes through.
void expectCleanFailure(SceneTracker& tracker, const BRep& current, const char* what) {
  const std::string before = brep::toJson(tracker.world());
  const std::uint32_t views = tracker.views();
  const std::string message = errorOf([&] { tracker.integrate(current, kOblique); });
  EXPECT_THAT(message, HasSubstr(what));
  EXPECT_THAT(message, HasSubstr("injected"));
  EXPECT_EQ(brep::toJson(tracker.world()), before);
  EXPECT_EQ(tracker.views(), views);
  fault::clear();
  const ViewReport report = tracker.integrate(current, kOblique);
  EXPECT_EQ(tracker.views(), views + 1);
  EXPECT_TRUE(tracker.world().validate().empty());
  EXPECT_GT(report.changes.added.size() + report.changes.validated.size(), 0u);
}

TEST_F(FaultTest, VulkanAllocationFailureOnTheFirstView) {
  SceneTracker tracker(trackerConfig());
  const std::uint64_t before = fault::injected(fault::Site::kVulkanAllocation);
  fault::failNth(fault::Site::kVulkanAllocation, 1);
  expectCleanFailure(tracker, testing::boxGridScene(20), "vkAllocateMemory");
  EXPECT_EQ(fault::injected(fault::Site::kVulkanAllocation), before + 1);
}

TEST_F(FaultTest, VulkanAllocationFailureWhileBuffersGrow) {
  SceneTracker tracker(trackerConfig());
  tracker.integrate(testing::boxGridScene(20), kOblique);
  fault::failNth(fault::Site::kVulkanAllocation, 1);  // the larger model needs larger vertex buffers
  expectCleanFailure(tracker, testing::boxGridScene(2000), "vkAllocateMemory");
  tracker.integrate(testing::boxGridScene(2000, 0.002), kOblique);
  EXPECT_TRUE(tracker.world().validate().empty());
}

TEST_F(FaultTest, VulkanSubmissionFailure) {
  SceneTracker tracker(trackerConfig());
  tracker.integrate(testing::boxGridScene(20), kOblique);
  fault::failNth(fault::Site::kVulkanSubmission, 1);
  expectCleanFailure(tracker, testing::boxGridScene(20, 0.001), "vkQueueSubmit");
}

TEST_F(FaultTest, LostDeviceIsReplacedAtTheNextView) {
  SceneTracker tracker(trackerConfig());
  tracker.integrate(testing::boxGridScene(20), kOblique);
  const std::string before = brep::toJson(tracker.world());
  fault::failNth(fault::Site::kVulkanDeviceLost, 1);
  const std::string message = errorOf([&] { tracker.integrate(testing::boxGridScene(20, 0.001), kOblique); });
  EXPECT_THAT(message, HasSubstr("VK_ERROR_DEVICE_LOST"));
  EXPECT_THAT(message, HasSubstr("the next view opens a new one"));
  EXPECT_EQ(brep::toJson(tracker.world()), before);
  EXPECT_EQ(tracker.views(), 1u);
  const ViewReport report = tracker.integrate(testing::boxGridScene(20, 0.001), kOblique);  // on a new device
  EXPECT_EQ(tracker.views(), 2u);
  EXPECT_TRUE(report.changes.removed.empty());
  EXPECT_GT(report.changes.validated.size(), 0u);
  EXPECT_THAT(tracker.projectorName(), ::testing::Not(HasSubstr("cpu-reference")));
}

TEST_F(FaultTest, LostProjectorRefusesEveryLaterCall) {
  gpu::ProjectorOptions options;
  options.validation = true;
  gpu::VulkanProjector projector(options);
  const auto sensor = sensor::nominalEnsensoN10();
  const BRep scene = testing::boxGridScene(20);
  fault::failNth(fault::Site::kVulkanDeviceLost, 1);
  EXPECT_THAT(errorOf([&] { projector.project(scene, sensor.camera, kOblique, sensor.limits); }),
              HasSubstr("VK_ERROR_DEVICE_LOST"));
  EXPECT_TRUE(projector.deviceLost());
  EXPECT_THAT(errorOf([&] { projector.project(scene, sensor.camera, kOblique, sensor.limits); }),
              HasSubstr("was lost; create a new Projector"));
}

// Every allocation and every submission of the first three views, failed one at a time.
TEST_F(FaultTest, EachVulkanCallOfTheFirstViewsFailsCleanly) {
  const std::vector<BRep> views = {testing::boxGridScene(20), testing::boxGridScene(200), testing::boxGridScene(600)};
  for (const fault::Site site : {fault::Site::kVulkanAllocation, fault::Site::kVulkanSubmission}) {
    for (std::uint64_t n = 1;; ++n) {
      SCOPED_TRACE(::testing::Message() << fault::toString(site) << " #" << n);
      // Registration makes no Vulkan call, and registering these exact 200- and 600-face views again
      // for every injected fault took 100 s more under the sanitizers: off here, on everywhere else.
      TrackerConfig config = trackerConfig();
      config.registration.enabled = false;
      SceneTracker tracker(config);
      const std::uint64_t fired = fault::injected(site);
      fault::failNth(site, n);
      std::optional<std::size_t> failed_view;
      for (std::size_t v = 0; v < views.size(); ++v) {
        const std::string before = brep::toJson(tracker.world());
        const std::string message = errorOf([&] { tracker.integrate(views[v], kOblique); });
        if (!message.empty()) {
          ASSERT_FALSE(failed_view) << "a second failure: " << message;
          EXPECT_THAT(message, HasSubstr("injected"));
          EXPECT_EQ(brep::toJson(tracker.world()), before);
          failed_view = v;
          tracker.integrate(views[v], kOblique);  // the same view again
        }
        ASSERT_TRUE(tracker.world().validate().empty());
      }
      fault::clear();
      if (fault::injected(site) == fired) break;  // fewer than n calls: every one has been failed once
      EXPECT_TRUE(failed_view.has_value());
      ASSERT_LT(n, 200u);
    }
  }
}

// Context added on the way out keeps what a program branches on.
TEST(ErrorContext, KeepsTheCodeAndTheLocation) {
  const Error inner("hole 2 lies outside", ErrorCode::kInvalidHole, ErrorLocation{.face = 7, .hole = 2, .element = {}});
  const Error outer = inner.withContext("scene.json").withContext("load");
  EXPECT_STREQ(outer.what(), "load: scene.json: hole 2 lies outside");
  EXPECT_EQ(outer.code(), ErrorCode::kInvalidHole);
  EXPECT_EQ(outer.where().face, 7u);
  EXPECT_EQ(outer.where().hole, 2u);
  EXPECT_FALSE(outer.where().element.has_value());
}

TEST_F(FaultTest, ReconstructionFailure) {
  TrackerConfig config = trackerConfig();
  SceneTracker tracker(config);
  const BRep scene = testing::boxGridScene(20);
  const recon::OrganizedCloud cloud = recon::renderCloud(scene, sensor::nominalEnsensoN10().camera.left, kOblique);
  tracker.integrate(cloud, kOblique);
  const std::string before = brep::toJson(tracker.world());
  fault::failNth(fault::Site::kReconstruction, 1);
  // The reconstruction's own code (kDiverged: the fault stands for a segmentation that did not reach an
  // answer) reaches the tracker's caller, with the tracker's context in front of the message.
  std::optional<Error> error;
  try {
    tracker.integrate(cloud, kOblique);
  } catch (const Error& e) {
    error = e;
  }
  ASSERT_TRUE(error.has_value()) << "integrate did not throw";
  EXPECT_EQ(error->code(), ErrorCode::kDiverged) << errorCodeName(error->code());
  EXPECT_THAT(error->what(), HasSubstr("integrate: reconstruction failed: reconstruct: injected fault"));
  EXPECT_EQ(brep::toJson(tracker.world()), before);
  EXPECT_EQ(tracker.views(), 1u);
  const ViewReport report = tracker.integrate(cloud, kOblique);
  EXPECT_EQ(tracker.views(), 2u);
  EXPECT_GT(report.timings.reconstruct_ms, 0.0);
  EXPECT_TRUE(report.changes.removed.empty());
  EXPECT_TRUE(tracker.world().validate().empty());
}

// A fault in each later stage of a view (registration, update, the recogniser after the update):
// integrate throws naming the stage, and the tracker's whole state (world, face history, hypotheses,
// view count: stateJson) is byte-for-byte what it was; the same view then goes through.
TEST_F(FaultTest, EachStageOfAViewFailsCleanlyAndLeavesTheWholeStateAsItWas) {
  TrackerConfig config = trackerConfig();
  config.recognize = true;
  brep::ObjectDatabase database;
  database.add(brep::ObjectModel{.name = "cube", .brep = BRep::build(brep::shapes::box({0.1, 0.1, 0.1}))});
  SceneTracker tracker(config, database);
  const BRep scene = testing::boxGridScene(20);
  const recon::OrganizedCloud cloud = recon::renderCloud(scene, sensor::nominalEnsensoN10().camera.left, kOblique);
  double time_s = 0;  // each view later than the last, so an update changes the faces' history too
  tracker.integrate(cloud, kOblique, {}, time_s);
  ASSERT_TRUE(config.registration.enabled);
  const std::pair<fault::Site, const char*> stages[] = {{fault::Site::kReconstruction, "reconstruct: injected fault"},
                                                        {fault::Site::kRegistration, "registration: injected fault"},
                                                        {fault::Site::kUpdate, "update: injected fault"},
                                                        {fault::Site::kRecognition, "recognizer: injected fault"}};
  for (const auto& [site, what] : stages) {
    SCOPED_TRACE(fault::toString(site));
    const std::string before = tracker.stateJson();
    const std::uint64_t fired = fault::injected(site);
    fault::failNth(site, 1);
    time_s += 1;
    const std::string message = errorOf([&] { tracker.integrate(cloud, kOblique, {}, time_s); });
    EXPECT_EQ(fault::injected(site), fired + 1) << "the stage was not reached";
    EXPECT_THAT(message, HasSubstr(what));
    EXPECT_TRUE(tracker.stateJson() == before)
        << "a failed view changed the tracker's state (world, history, hypotheses or views)";
    fault::clear();
    const std::uint32_t views = tracker.views();
    tracker.integrate(cloud, kOblique, {}, time_s);
    EXPECT_EQ(tracker.views(), views + 1);
    EXPECT_TRUE(tracker.world().validate().empty());
  }
}

// The loader reads VK_ICD_FILENAMES at every vkCreateInstance: pointing it at nothing leaves no device.
struct NoVulkanDevice : ::testing::Test {
  void SetUp() override {
    for (const char* name : {"VK_ICD_FILENAMES", "VK_DRIVER_FILES"}) {
      if (const char* v = std::getenv(name)) saved.emplace_back(name, v);
      ::setenv(name, "/nonexistent/facet_no_driver.json", 1);
    }
  }
  void TearDown() override {
    ::unsetenv("VK_ICD_FILENAMES");
    ::unsetenv("VK_DRIVER_FILES");
    for (const auto& [name, value] : saved) ::setenv(name.c_str(), value.c_str(), 1);
  }
  std::vector<std::pair<std::string, std::string>> saved;
};

TEST_F(NoVulkanDevice, IsAClearErrorByDefault) {
  const std::string message = errorOf([] { SceneTracker tracker(trackerConfig()); });
  EXPECT_THAT(message, HasSubstr("Vulkan"));
  EXPECT_THAT(message, HasSubstr("cpu_fallback"));
}

// Vulkan failures carry ErrorCode::kBackend, for a program to branch on.
TEST_F(NoVulkanDevice, IsABackendError) {
  try {
    gpu::VulkanProjector projector;
    ADD_FAILURE() << "a projector without a Vulkan driver";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kBackend) << e.what();
  }
  try {  // the tracker passes the code on
    SceneTracker tracker(trackerConfig());
    ADD_FAILURE() << "a tracker without a Vulkan driver";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kBackend) << e.what();
  }
}

TEST(VulkanDevice, NoMatchingDeviceIsABackendError) {
  if (const char* env = std::getenv("FACET_VK_DEVICE"); env != nullptr && *env != '\0') {
    GTEST_SKIP() << "FACET_VK_DEVICE overrides the device name";
  }
  gpu::ProjectorOptions options;
  options.device_name = "facet-no-such-device";
  try {
    gpu::VulkanProjector projector(options);
    ADD_FAILURE() << "a projector on a device that does not exist";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kBackend) << e.what();
    EXPECT_THAT(e.what(), HasSubstr("no Vulkan 1.2 device matching 'facet-no-such-device'"));
  }
}

TEST_F(NoVulkanDevice, FallsBackToTheCpuReferenceWhenAskedTo) {
  TrackerConfig config = trackerConfig();
  config.projector.cpu_fallback = true;
  SceneTracker tracker(config);
  EXPECT_THAT(tracker.projectorName(), HasSubstr("cpu-reference (fallback"));
  const ViewReport report = tracker.integrate(testing::boxGridScene(20), kOblique);
  EXPECT_GT(report.changes.added.size(), 0u);
  EXPECT_TRUE(tracker.world().validate().empty());
}

// ---- Bad input: each answer is a facet::Error that names the problem. ----

std::filesystem::path scratch(const std::string& name, const std::string& bytes) {
  const auto path = std::filesystem::temp_directory_path() / ("facet_hardening_" + name);
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

std::string boxJson() { return brep::toJson(BRep::build(brep::shapes::box({0.1, 0.1, 0.1}))); }

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? s : s.replace(at, from.size(), to);
}

TEST(BadInput, BRepJsonWithAFieldOfTheWrongType) {
  EXPECT_THAT(errorOf([] { brep::fromJson(replaced(boxJson(), "\"support\": 0", "\"support\": \"many\"")); }),
              HasSubstr("B-Rep JSON"));
  EXPECT_THAT(errorOf([] { brep::fromJson(replaced(boxJson(), "\"snap_tol_m\":", "\"snap_tol_m\": \"x\", \"o\":")); }),
              HasSubstr("B-Rep JSON"));
}

TEST(BadInput, BRepJsonWithAbsurdBuildParams) {
  EXPECT_THAT(errorOf([] { brep::fromJson(replaced(boxJson(), "\"snap_tol_m\":", "\"snap_tol_m\": -1, \"o\":")); }),
              HasSubstr("snap_tol_m = -1 is outside"));
  EXPECT_THAT(errorOf([] { brep::fromJson(replaced(boxJson(), "\"snap_tol_m\":", "\"snap_tol_m\": 1e-300, \"o\":")); }),
              HasSubstr("below 1e-9"));
}

TEST(BadInput, BRepCoordinatesBeyondTenKilometres) {
  auto faces = brep::shapes::box({0.1, 0.1, 0.1});
  for (auto& p : faces[0].outer) p.x() += 1e30;
  EXPECT_THAT(errorOf([&] { BRep::build(faces); }), HasSubstr("out-of-range"));
}

TEST(BadInput, DepthPngClaimingAHugeSize) {
  // Signature + IHDR of a 100000 x 100000 16-bit grey image, no data: refused before libpng reads it.
  std::string png = "\x89PNG\r\n\x1a\n";
  png += std::string("\0\0\0\x0dIHDR", 8) + std::string("\0\x01\x86\xa0\0\x01\x86\xa0\x10\0\0\0\0", 13) + "crc!";
  EXPECT_THAT(errorOf([&] { recon::loadDepthPng(scratch("huge.png", png)); }), HasSubstr("larger than facet reads"));
  EXPECT_THAT(errorOf([&] { recon::loadDepthPng(scratch("sig_only.png", png.substr(0, 8))); }), HasSubstr("no IHDR"));
}

std::string pcdHeader(const std::string& size, const std::string& count, long w, long h, const std::string& data) {
  return "VERSION 0.7\nFIELDS x y z\nSIZE " + size + "\nTYPE F F F\nCOUNT " + count + "\nWIDTH " + std::to_string(w) +
         "\nHEIGHT " + std::to_string(h) + "\nPOINTS " + std::to_string(w * h) + "\nDATA " + data + "\n";
}

TEST(BadInput, PcdWhoseHeaderPromisesMoreThanTheFileHolds) {
  EXPECT_THAT(
      errorOf([] { recon::loadPcd(scratch("big.pcd", pcdHeader("4 4 4", "1 1 1", 1 << 20, 1 << 10, "ascii"))); }),
      HasSubstr("larger than facet reads"));
  EXPECT_THAT(errorOf([] {
                recon::loadPcd(scratch("ascii.pcd", pcdHeader("4 4 4", "1 1 1", 1000, 1000, "ascii") + "1 2 3\n"));
              }),
              HasSubstr("truncated"));
  EXPECT_THAT(
      errorOf([] {
        recon::loadPcd(scratch("size3.pcd",
                               "FIELDS x y z w\nSIZE 4 4 4 3\nTYPE F F F U\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3 4\n"));
      }),
      HasSubstr("field 'w' has an unsupported SIZE 3"));
  EXPECT_THAT(
      errorOf([] { recon::loadPcd(scratch("count.pcd", pcdHeader("4 4 4", "1 0 1", 1, 1, "ascii") + "1 2 3\n")); }),
      HasSubstr("COUNT 0"));
  std::string lzf = pcdHeader("4 4 4", "1 1 1", 1000, 1000, "binary_compressed");
  const std::uint32_t sizes[2] = {4, 12000000};
  lzf.append(reinterpret_cast<const char*>(sizes), 8)
      .append(
          "\x03"
          "abc",
          4);
  EXPECT_THAT(errorOf([&] { recon::loadPcd(scratch("lzf.pcd", lzf)); }), HasSubstr("cannot unpack"));
}

TEST(BadInput, ObservationsWithAFieldOfTheWrongType) {
  EXPECT_THAT(errorOf([] { calib::parseObservations(R"({"robot": {"name": 5, "joints": []}})", "test"); }),
              HasSubstr("observations test"));
  EXPECT_THAT(errorOf([] { calib::parseObservations("[1, 2]", "test"); }), HasSubstr("must be a JSON object"));
  EXPECT_THAT(errorOf([] { calib::parseObservations("{", "test"); }), HasSubstr("observations test"));
}

TEST(BadInput, ScenarioThatIsNotAnObject) {
  EXPECT_THAT(errorOf([] { sim::parseScenario("[]", "test"); }), HasSubstr("test: a scenario is a JSON object"));
  EXPECT_THAT(errorOf([] { sim::parseScenario("{\"name\": 3}", "test"); }), HasSubstr("test"));
  EXPECT_THAT(errorOf([] { sim::parseScenario("{\"name\": \"x\", \"description\": 3}", "test"); }),
              HasSubstr("test: [json.exception.type_error"));
}

}  // namespace
}  // namespace facet
