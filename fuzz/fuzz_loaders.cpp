// The small configuration and pose files, in one target to keep CI short: the first byte picks the
// loader ((byte - '0') mod 7: the corpus uses the digits '0'..'6'), the rest is the file. Each loader
// throws facet::Error with a message, or returns a value the library can use as it is:
//   0 TrackerConfig::fromFile  sensor as for 1; change and update parameters finite and not negative;
//                              the working surface builds into a valid B-Rep; the change parameters
//                              write back to a document that reads back to the same document
//   1 loadSensorConfig         camera and limits pass check(), every number finite
//   2 loadIntrinsics (.txt)    fx, fy positive and cx, cy finite; size 0 (unknown) or in 1..65536
//   3 loadIntrinsics (.json)   the same
//   4 loadPoseTxt              a pose that passes sensor::checkRigid (what integrate and the projector
//                              ask for), and that reads back from its own 17-digit text
//   5 scene::loadHypotheses   (facet update --hypotheses) id and model are those the document holds,
//                              a score (ignored) is a number or an object of numbers, T_world_model passes checkRigid; writes
//                              back to the same document
//   6 loadTableConfig          unit normal, finite offset, at least 3 finite extent points, tolerances
//                              finite and not negative
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "facet/brep/brep.hpp"
#include "facet/change/change.hpp"
#include "facet/change/params_json.hpp"
#include "facet/core/error.hpp"
#include "facet/recon/io.hpp"
#include "facet/sensor/camera.hpp"
#include "facet/tracker/tracker.hpp"
#include "facet/update/update.hpp"
#include "fuzz_util.hpp"

namespace {

namespace fs = std::filesystem;

// The sensor file a tracker config may name by its usual name, beside it.
constexpr const char* kNominalSensor = R"json({
  "model": "ENSENSO N10 (nominal)", "nominal": true,
  "camera": {"width": 752, "height": 480, "fx": 600.0, "fy": 600.0, "cx": 375.5, "cy": 239.5},
  "baseline_m": 0.100,
  "limits": {"range_min_m": 0.30, "range_max_m": 1.40, "incidence_max_deg": 60.0, "stereo_check": true,
             "stereo_depth_tol_m": 0.004, "min_face_pixels": 30}
})json";

// A folder of its own per process for tracker configs, so that a relative sensor path reaches only
// the sensor file put there (the scratch files have other names, and they change as the input does).
fs::path writeTrackerConfig(const std::uint8_t* data, std::size_t size) {
  static const fs::path dir = [] {
    fs::path d = facet::fuzz::scratchFile("-tracker");
    fs::create_directories(d);
    std::ofstream(d / "ensenso_n10.json") << kNominalSensor;
    return d;
  }();
  const fs::path path = dir / "tracker.json";
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

bool finiteNonNegative(double v) { return std::isfinite(v) && v >= 0; }

void checkSensor(const facet::sensor::SensorConfig& c, const char* what) {
  facet::fuzz::expectNoError([&] { c.camera.check(); }, what);
  facet::fuzz::expectNoError([&] { c.limits.check(); }, what);
  const auto& k = c.camera.left;
  FACET_FUZZ_EXPECT(std::isfinite(k.fx) && std::isfinite(k.fy) && std::isfinite(k.cx) && std::isfinite(k.cy) &&
                        std::isfinite(c.camera.baseline_m()),
                    "a sensor file with a non-finite camera value was accepted");
  const auto& l = c.limits;
  FACET_FUZZ_EXPECT(std::isfinite(l.range_min_m) && std::isfinite(l.range_max_m) &&
                        std::isfinite(l.incidence_max_rad) && std::isfinite(l.stereo_depth_tol_m),
                    "a sensor file with a non-finite limit was accepted");
}

void checkTracker(const facet::TrackerConfig& c) {
  checkSensor(c.sensor, "the tracker config's sensor fails check()");
  const auto& eta = c.change.eta;
  const auto& phi = c.change.phi;
  FACET_FUZZ_EXPECT(finiteNonNegative(eta.normal_angle_max_rad) && finiteNonNegative(eta.plane_distance_max_m) &&
                        finiteNonNegative(eta.overlap_min) && finiteNonNegative(phi.depth_tol_m) &&
                        finiteNonNegative(phi.depth_tol_per_m2) && phi.seen_pixels_min >= 0 &&
                        finiteNonNegative(phi.seen_fraction_min) && finiteNonNegative(phi.seen_through_min) &&
                        finiteNonNegative(phi.present_fraction_min) && finiteNonNegative(phi.explained_fraction_min) &&
                        std::isfinite(phi.through_margin) && phi.through_margin >= 1.0 &&
                        std::isfinite(phi.supersede_fit_ratio) && phi.supersede_fit_ratio >= 1.0 &&
                        finiteNonNegative(phi.supersede_fit_margin_m) && finiteNonNegative(phi.supersede_cover_min) &&
                        phi.supersede_cover_min <= 1.0 && finiteNonNegative(phi.pose_sigma_k),
                    "a tracker config with a negative or non-finite change parameter was accepted");
  const auto& u = c.update;
  FACET_FUZZ_EXPECT(u.rings >= 0 && u.aging_views >= 0 && finiteNonNegative(u.aging_seconds) &&
                        finiteNonNegative(u.closure_gap_m) && finiteNonNegative(u.companion_reach_m) &&
                        finiteNonNegative(u.snap_tol_m),
                    "a tracker config with a negative or non-finite update parameter was accepted");
  if (c.working_surface) {
    FACET_FUZZ_EXPECT(c.working_surface->working_surface, "the working surface is not marked as one");
    const facet::brep::BRep table =
        facet::fuzz::expectNoError([&] { return facet::brep::BRep::build({*c.working_surface}); },
                                   "the tracker config's working surface does not build");
    facet::fuzz::expectValid(table.validate(), "the tracker config's working surface is invalid");
  }
  // The change parameters have a writer: what it writes reads back to the same document.
  const std::string once = facet::change::paramsToJson(c.change).dump(2);
  const fs::path path = facet::fuzz::scratchFile("-change.json");
  std::ofstream(path, std::ios::trunc) << once;
  const std::string twice =
      facet::fuzz::expectNoError([&] { return facet::change::paramsToJson(facet::change::loadParams(path)).dump(2); },
                                 "change::loadParams() refused what paramsToJson() wrote");
  FACET_FUZZ_EXPECT(twice == once, "change parameters changed in a write/read round trip");
}

void checkIntrinsics(const facet::sensor::PinholeCamera& K) {
  FACET_FUZZ_EXPECT(std::isfinite(K.fx) && K.fx > 0 && std::isfinite(K.fy) && K.fy > 0,
                    "intrinsics with a focal length that is not finite and positive were accepted");
  FACET_FUZZ_EXPECT(std::isfinite(K.cx) && std::isfinite(K.cy),
                    "intrinsics with a non-finite principal point were accepted");
  FACET_FUZZ_EXPECT(K.width >= 0 && K.width <= 65536 && K.height >= 0 && K.height <= 65536,
                    "intrinsics with an image size out of range were accepted");
}

std::string poseText(const Eigen::Isometry3d& T) {
  std::string out;
  char buf[40];
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      std::snprintf(buf, sizeof buf, "%.17g%c", T.matrix()(r, c), c == 3 ? '\n' : ' ');
      out += buf;
    }
  }
  return out;
}

void checkPose(const Eigen::Isometry3d& T) {
  facet::fuzz::expectNoError([&] { facet::sensor::checkRigid(T, "loadPoseTxt's pose"); },
                             "loadPoseTxt() returned a pose that checkRigid() refuses");
  const fs::path path = facet::fuzz::scratchFile("-pose-again.txt");
  std::ofstream(path, std::ios::trunc) << poseText(T);
  const Eigen::Isometry3d again = facet::fuzz::expectNoError([&] { return facet::recon::loadPoseTxt(path); },
                                                             "loadPoseTxt() refused a pose it returned, written back");
  FACET_FUZZ_EXPECT((again.matrix() - T.matrix()).cwiseAbs().maxCoeff() <= 1e-12,
                    "a pose changed in a write/read round trip");
}

void checkHypotheses(const std::string& text, const std::vector<facet::scene::Hypothesis>& hs) {
  // Accepted: the document is an array with one object per hypothesis, read for what it says.
  const nlohmann::json doc = nlohmann::json::parse(text);
  FACET_FUZZ_EXPECT(doc.is_array() && doc.size() == hs.size(), "loadHypotheses() lost or invented a hypothesis");
  for (std::size_t i = 0; i < hs.size(); ++i) {
    const nlohmann::json& d = doc[i];
    FACET_FUZZ_EXPECT(d.is_object() && d.contains("id") && d.contains("model"),
                      "loadHypotheses() accepted a hypothesis without id or model");
    const nlohmann::json& id = d.at("id");
    FACET_FUZZ_EXPECT(id.is_number_unsigned() && id.get<std::uint64_t>() == hs[i].id,
                      "loadHypotheses() accepted an id that is not the document's (negative, fractional, too large)");
    const nlohmann::json& model = d.at("model");
    FACET_FUZZ_EXPECT(model.is_string() && model.get<std::string>() == hs[i].model,
                      "loadHypotheses() accepted a model that is not the document's string");
    const auto scoreOk = [](const nlohmann::json& s) {
      return s.is_number() ||
             (s.is_object() && std::all_of(s.begin(), s.end(), [](const nlohmann::json& v) { return v.is_number(); }));
    };
    FACET_FUZZ_EXPECT(!d.contains("score") || scoreOk(d.at("score")),
                      "loadHypotheses() accepted a score that is neither a number nor an object of numbers");
    facet::fuzz::expectNoError([&] { facet::sensor::checkRigid(hs[i].T_world_model, "hypothesis pose"); },
                               "loadHypotheses() returned a pose that checkRigid() refuses");
  }
  const std::string once = facet::scene::hypothesesToJson(hs);
  const fs::path path = facet::fuzz::scratchFile("-hypotheses-again.json");
  std::ofstream(path, std::ios::trunc) << once;
  const std::string twice =
      facet::fuzz::expectNoError([&] { return facet::scene::hypothesesToJson(facet::scene::loadHypotheses(path)); },
                                 "loadHypotheses() refused what it read, written back");
  FACET_FUZZ_EXPECT(twice == once, "hypotheses changed in a write/read round trip");
}

void checkTable(const facet::recon::TableConfig& t) {
  const auto& n = t.plane_world.normal;
  FACET_FUZZ_EXPECT(n.allFinite() && std::abs(n.norm() - 1.0) <= 1e-9 && std::isfinite(t.plane_world.offset_m),
                    "a table config with a plane that is not finite or not unit was accepted");
  FACET_FUZZ_EXPECT(t.extent_world.size() >= 3, "a table config with fewer than 3 extent points was accepted");
  for (const auto& p : t.extent_world) {
    FACET_FUZZ_EXPECT(p.allFinite(), "a table config with a non-finite extent point was accepted");
  }
  FACET_FUZZ_EXPECT(finiteNonNegative(t.normal_tol_rad) && finiteNonNegative(t.offset_tol_m),
                    "a table config with a negative or non-finite tolerance was accepted");
}

// FACET_FUZZ_VERBOSE=1 prints each verdict (to see that the corpus reaches the checks).
const bool kVerbose = std::getenv("FACET_FUZZ_VERBOSE") != nullptr;

// Runs `load` on the file; a facet::Error (with a message) is a refusal, anything else escapes.
template <typename Load, typename Check>
void expectLoad(Load load, Check check) {
  decltype(load()) value;
  try {
    value = load();
  } catch (const facet::Error& e) {
    facet::fuzz::expectMessage(e);
    if (kVerbose) std::fprintf(stderr, "refused: %s\n", e.what());
    return;
  }
  if (kVerbose) std::fprintf(stderr, "accepted\n");
  check(value);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::uint8_t* body = data + 1;
  const std::size_t n = size - 1;
  using facet::fuzz::writeScratch;
  switch (static_cast<std::uint8_t>(data[0] - '0') % 7) {
    case 0: {
      const fs::path path = writeTrackerConfig(body, n);
      expectLoad([&] { return facet::TrackerConfig::fromFile(path); }, checkTracker);
      break;
    }
    case 1: {
      const fs::path path = writeScratch(body, n, "-sensor.json");
      expectLoad([&] { return facet::sensor::loadSensorConfig(path); },
                 [](const auto& c) { checkSensor(c, "loadSensorConfig() returned a sensor that fails check()"); });
      break;
    }
    case 2: {
      const fs::path path = writeScratch(body, n, "-intrinsics.txt");
      expectLoad([&] { return facet::recon::loadIntrinsics(path); }, checkIntrinsics);
      break;
    }
    case 3: {
      const fs::path path = writeScratch(body, n, "-intrinsics.json");
      expectLoad([&] { return facet::recon::loadIntrinsics(path); }, checkIntrinsics);
      break;
    }
    case 4: {
      const fs::path path = writeScratch(body, n, "-pose.txt");
      expectLoad([&] { return facet::recon::loadPoseTxt(path); }, checkPose);
      break;
    }
    case 6: {
      const fs::path path = writeScratch(body, n, "-table.json");
      expectLoad([&] { return facet::recon::loadTableConfig(path); }, checkTable);
      break;
    }
    default: {
      const fs::path path = writeScratch(body, n, "-hypotheses.json");
      const std::string text(reinterpret_cast<const char*>(body), n);
      expectLoad([&] { return facet::scene::loadHypotheses(path); },
                 [&](const auto& hs) { checkHypotheses(text, hs); });
      break;
    }
  }
  return 0;
}

#ifdef FACET_LIBFUZZER
// Byte mutations rarely turn `"rings": 2` into `"rings": -2`: one parser's coverage is shared by all
// the JSON loaders, so a changed value brings no new coverage and is not kept. Half of the mutations
// therefore parse the file and set one value (or add one field) to a number or type a loader may
// mishandle; text files (intrinsics, pose) get one number replaced. The rest are libFuzzer's own.
extern "C" std::size_t LLVMFuzzerMutate(std::uint8_t* data, std::size_t size, std::size_t max_size);

namespace {

const char* const kFields[] = {"rings",
                               "aging_views",
                               "aging_seconds",
                               "closure_gap_m",
                               "companion_reach_m",
                               "size_m",
                               "T_world_table",
                               "seen_pixels_min",
                               "depth_tol_per_m2",
                               "overlap_min",
                               "explained_fraction_min",
                               "supersede_fit_ratio",
                               "supersede_cover_min",
                               "pose_sigma_k",
                               "width",
                               "height",
                               "fx",
                               "cx",
                               "baseline_m",
                               "range_min_m",
                               "incidence_max_deg",
                               "stereo_depth_tol_m",
                               "min_face_pixels",
                               "K",
                               "id",
                               "model",
                               "score",
                               "offset_tol_m",
                               "normal",
                               "extent",
                               "sensor",
                               "limits",
                               "working_surface",
                               "update",
                               "change"};

nlohmann::json oddValue(std::minstd_rand& rng, const nlohmann::json& old) {
  const double x = old.is_number() ? old.get<double>() : 1.0;
  switch (rng() % 14) {
    case 0:
      return -1;
    case 1:
      return 0;
    case 2:
      return -x;
    case 3:
      return x * 1e6;
    case 4:
      return 1e300;
    case 5:
      return -1e300;
    case 6:
      return 4294967296.0;
    case 7:
      return 1.5;
    case 8:
      return x * (1.0 + 1e-5);
    case 9:
      return "1";
    case 10:
      return nullptr;
    case 11:
      return nlohmann::json::array({x, 0.0});
    case 12:
      return nlohmann::json::object();
    default:
      return 1e-320;
  }
}

void collect(nlohmann::json& j, std::vector<nlohmann::json*>& out) {
  out.push_back(&j);
  if (j.is_structured()) {
    for (auto& child : j) collect(child, out);
  }
}

bool mutateJson(std::string& body, std::minstd_rand& rng) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(body);
  } catch (const nlohmann::json::exception&) {
    return false;
  }
  std::vector<nlohmann::json*> nodes;
  collect(j, nodes);
  nlohmann::json& node = *nodes[rng() % nodes.size()];
  if (node.is_object() && rng() % 2 == 0) {
    node[kFields[rng() % std::size(kFields)]] = oddValue(rng, nullptr);
  } else {
    node = oddValue(rng, node);
  }
  try {
    body = j.dump();
  } catch (const nlohmann::json::exception&) {  // strings that are not UTF-8
    return false;
  }
  return true;
}

bool mutateNumbers(std::string& body, std::minstd_rand& rng) {
  std::istringstream in(body);
  std::vector<std::string> tokens;
  for (std::string t; in >> t;) tokens.push_back(t);
  if (tokens.empty()) return false;
  const char* const odd[] = {"inf",    "nan",     "-inf",    "-1",    "0",    "1e300",
                             "1e-320", "1.00001", "0.99999", "1e400", "0x1p0"};
  std::string& t = tokens[rng() % tokens.size()];
  t = rng() % 4 == 0 ? "-" + t : odd[rng() % std::size(odd)];
  body.clear();
  for (std::size_t i = 0; i < tokens.size(); ++i) body += tokens[i] + (i % 4 == 3 ? "\n" : " ");
  return true;
}

}  // namespace

extern "C" std::size_t LLVMFuzzerCustomMutator(std::uint8_t* data, std::size_t size, std::size_t max_size,
                                               unsigned int seed) {
  std::minstd_rand rng(seed);
  if (size > 1 && rng() % 2 == 0) {
    std::string body(reinterpret_cast<const char*>(data) + 1, size - 1);
    const unsigned loader = static_cast<std::uint8_t>(data[0] - '0') % 7;
    const bool text = loader == 2 || loader == 4;
    if ((text ? mutateNumbers(body, rng) : mutateJson(body, rng)) && body.size() + 1 <= max_size) {
      std::memcpy(data + 1, body.data(), body.size());
      return body.size() + 1;
    }
  }
  return LLVMFuzzerMutate(data, size, max_size);
}
#endif
