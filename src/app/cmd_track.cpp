// facet track SEQUENCE | --bag FILE.bag --out DIR [--depth-scale S] [--intrinsics K --size WxH] [--sensor FILE] [--table auto|FILE]
//             [--objects DIR] [--policy P] [--registration on|off] [--frames A:B] [--state FILE [--resume]]
//             [--cpu]
// A robot's recorded views through one SceneTracker, in order: per view the four sets, the deletions
// and their rules, the registration's correction and the stage times (result.json), the world after
// every view (worlds/), overlays (views/), the final world.json, report.html and, with --state, the
// tracker's whole state after every view, to resume from after a crash.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <numbers>
#include <optional>

#include "app/commands.hpp"
#include "app/report_html.hpp"
#include "core/image_io.hpp"
#include "core/json_util.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/recon/io.hpp"
#include "facet/tracker/sequence.hpp"
#include "facet/tracker/tracker.hpp"
#include "facet/tracker/working_surface.hpp"
#ifdef FACET_HAVE_ROSBAG
#include "bag.hpp"
#endif

namespace facet::app {
namespace {

namespace fs = std::filesystem;

struct TrackOptions {
  std::string sequence, out, config, intrinsics, size, sensor, table, objects, policy, frames, state;
  std::string bag, depth_topic = "/camera/depth/image_rect_raw", cloud_topic, info_topic, world_frame, camera_frame;
  double tf_max_gap_s = 0.5;
  double depth_scale_m = 0.0;
  bool resume = false, cpu = false;
  RegistrationOptions registration;
};

// What the run's outputs name as the sequence: the folder or manifest, or the bag.
const std::string& sequenceName(const TrackOptions& o) { return o.bag.empty() ? o.sequence : o.bag; }

// "A:B" (0-based, B exclusive, either side may be empty) over n views.
std::pair<std::size_t, std::size_t> frameRange(const std::string& text, std::size_t n) {
  if (text.empty()) return {0, n};
  const auto colon = text.find(':');
  const auto number = [&](const std::string& s, std::size_t fallback) -> std::size_t {
    if (s.empty()) return fallback;
    std::size_t used = 0;
    unsigned long long v = 0;
    try {
      v = std::stoull(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != s.size())
      throw Error(fmt::format("--frames '{}': expected A:B with frame positions (0-based, B exclusive)", text));
    return static_cast<std::size_t>(v);
  };
  if (colon == std::string::npos) throw Error(fmt::format("--frames '{}': expected A:B, e.g. 0:10", text));
  const std::size_t a = number(text.substr(0, colon), 0), b = std::min(number(text.substr(colon + 1), n), n);
  if (a >= b) throw Error(fmt::format("--frames '{}': no frame in [{}, {}) of the sequence's {}", text, a, b, n));
  return {a, b};
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

// One view's record in result.json: facet run's per-view keys where they apply.
nlohmann::json viewJson(const ViewReport& r, const sequence::View& view, std::size_t position,
                        std::size_t world_before) {
  const change::ChangeSet& c = r.changes;
  nlohmann::json deletions = nlohmann::json::array();
  for (const auto& d : r.update.deleted) {
    nlohmann::json jd = {{"face", d.face}, {"rule", update::toString(d.rule)}};
    if (d.hypothesis) jd["hypothesis"] = *d.hypothesis;
    deletions.push_back(jd);
  }
  const registration::RegistrationResult& g = r.registration;
  nlohmann::json j = {{"view", r.view},
                      {"label", view.name},
                      {"frame", position},
                      {"depth", view.depth.empty() ? view.cloud.string() : view.depth.string()},
                      {"color", view.color.empty() ? nlohmann::json(nullptr) : nlohmann::json(view.color.string())},
                      {"current_faces", r.current_faces},
                      {"coverage", r.coverage},
                      {"added", c.added},
                      {"validated", c.validated},
                      {"removed", c.removed},
                      {"occluded", c.occluded},
                      {"deleted", r.update.deleted.size()},
                      {"deletions", deletions},
                      {"inserted", r.update.inserted},
                      {"merged", r.update.merged},
                      {"world_faces_before", world_before},
                      {"world_faces_after", r.world_faces},
                      {"T_world_cam", json::fromPose(view.T_world_cam)},
                      {"T_world_cam_integrated", json::fromPose(g.T_world_cam)},
                      {"registration",
                       {{"used", g.used},
                        {"translation_mm", g.translation_m * 1e3},
                        {"rotation_deg", g.rotation_deg},
                        {"sigma_translation_mm", g.sigma.tail<3>().norm() * 1e3},
                        {"sigma_rotation_deg", g.sigma.head<3>().norm() * 180.0 / std::numbers::pi},
                        {"matched_faces", g.matched_faces},
                        {"current_faces", g.current_faces}}},
                      {"recognitions", recog::recognitionsToJson(r.recognitions)},
                      {"timings_ms", r.timings.toJson()}};
  if (view.time_s) j["time_s"] = *view.time_s;
  j["depth_spread_m"] = r.depth_spread_m;
  if (r.depth_agree_corrected > 0 || r.depth_agree_reported > 0) {
    j["depth_check"] = {{"agree_corrected", r.depth_agree_corrected},
                        {"agree_reported", r.depth_agree_reported},
                        {"correction_dropped", r.correction_dropped}};
  }
  return j;
}

// The records of the run a state file was saved in, from its result.json: up to and including the
// one that brought the tracker to `views` integrated views (refused views in between kept; one refused
// after it, which the state does not know of, is run again).
nlohmann::json previousViews(const fs::path& dir, std::uint32_t views) {
  // A run that stopped: its records, one JSON object a line (a last line cut by the crash ignored);
  // a run that finished: its result.json.
  std::vector<nlohmann::json> records;
  if (const fs::path lines = dir / ".partial" / "views.jsonl"; fs::exists(lines)) {
    std::ifstream in(lines);
    for (std::string line; std::getline(in, line);) {
      nlohmann::json v = nlohmann::json::parse(line, nullptr, false);
      if (v.is_discarded()) break;
      records.push_back(std::move(v));
    }
  } else if (fs::exists(dir / "result.json")) {
    const nlohmann::json j = json::readFile(dir / "result.json");
    const nlohmann::json& v = json::field(j, "views", (dir / "result.json").string());
    if (v.is_array()) records.assign(v.begin(), v.end());
  }
  nlohmann::json kept = nlohmann::json::array();
  std::uint32_t integrated = 0;
  for (std::size_t k = 0; k < records.size() && integrated < views; ++k) {
    kept.push_back(records[k]);
    integrated += records[k].contains("refused") ? 0 : 1;
  }
  if (integrated == views) return kept;
  throw Error(
      fmt::format("--resume: the state holds {} views, but no record of them under {}; run again without --resume",
                  views, dir.string()),
      ErrorCode::kInvalidFile);
}

// Where the views come from: a sequence folder or manifest (the views' files), or a ROS bag (its
// messages, with the poses looked up in its tf). `seq` holds the views' names, poses and times either way.
struct FrameSource {
  sequence::Sequence seq;
  std::string name;                             // the folder, the manifest or the bag, for the report
  std::optional<sensor::PinholeCamera> camera;  // a bag's camera info
  // View k's cloud (seen with the camera, metres per unit of a 16-bit depth image), and what its record
  // names as its depth.
  std::function<recon::OrganizedCloud(std::size_t, const sequence::View&, const sensor::PinholeCamera&, double)> load;
  std::function<std::string(std::size_t, const sequence::View&)> where;
};

FrameSource openSource(const TrackOptions& o) {
  FrameSource s;
  if (o.bag.empty()) {
    if (o.sequence.empty()) throw Error("track: give a sequence folder or manifest, or --bag FILE.bag");
    s.seq = sequence::open(o.sequence);
    s.name = o.sequence;
    s.load = [](std::size_t, const sequence::View& view, const sensor::PinholeCamera& cam, double scale) {
      // No camera yet (a PCD sequence without intrinsics): the cloud as it is, to estimate one from.
      if (cam.width == 0 && !view.cloud.empty()) return recon::loadPcd(view.cloud);
      return sequence::loadCloud(view, cam, scale);
    };
    s.where = [](std::size_t, const sequence::View& view) {
      return view.depth.empty() ? view.cloud.string() : view.depth.string();
    };
    return s;
  }
#ifdef FACET_HAVE_ROSBAG
  rosio::BagOptions b;
  b.depth_topic = o.depth_topic;
  b.cloud_topic = o.cloud_topic;
  b.info_topic = o.info_topic;
  b.world_frame = o.world_frame;
  b.camera_frame = o.camera_frame;
  b.max_tf_gap_s = o.tf_max_gap_s;
  auto bag = std::make_shared<rosio::BagSequence>(rosio::BagSequence::open(o.bag, b));
  s.seq.root = o.bag;
  for (const rosio::BagView& v : bag->views()) {
    s.seq.views.push_back(sequence::View{.name = v.name, .T_world_cam = v.T_world_cam, .time_s = v.stamp_s});
  }
  s.name = bag->describe();
  s.camera = bag->camera();
  s.seq.depth_scale_m = rosio::kRep118DepthScale_m;  // --depth-scale overrides it, as a manifest's
  s.load = [bag](std::size_t k, const sequence::View&, const sensor::PinholeCamera& cam, double scale) {
    return bag->cloud(k, cam, scale);
  };
  const std::string topic = o.cloud_topic.empty() ? o.depth_topic : o.cloud_topic;
  s.where = [topic](std::size_t, const sequence::View& view) {
    return fmt::format("{}@{:.6f}", topic, view.time_s.value_or(0.0));
  };
  return s;
#else
  throw Error(
      fmt::format("--bag {}: this facet was built without ROS (configure with -DFACET_ROS=ON and Debian's "
                  "librosbag-dev, libtf2-dev, libsensor-msgs-dev: make deps installs them)",
                  o.bag));
#endif
}

// The frames chosen ([first, last) of the sequence's views) and the metres per depth unit.
struct TrackFrames {
  std::size_t first = 0, last = 0;
  double depth_scale = 0.0;
};

TrackFrames trackFrames(const TrackOptions& o, const sequence::Sequence& seq) {
  const std::pair<std::size_t, std::size_t> range = frameRange(o.frames, seq.views.size());
  const double depth_scale = o.depth_scale_m > 0 ? o.depth_scale_m : seq.depth_scale_m.value_or(0.0);
  const bool has_depth =
      std::any_of(seq.views.begin(), seq.views.end(), [](const sequence::View& v) { return !v.depth.empty(); });
  if (has_depth && !(depth_scale > 0)) {
    throw Error(fmt::format("{}: depth images need --depth-scale (metres per unit: 0.001 for mm, 0.0001 for 0.1 mm)",
                            sequenceName(o)));
  }
  return {range.first, range.second, depth_scale};
}

// The tracker's configuration: the configuration file (or a recorded sequence's defaults) first, then
// the options, which override it. The camera: --intrinsics, else the sequence's intrinsics.txt (a
// sensor file then gives the limits only), else the sensor file's; the size from --size, else the
// first frame's image.
TrackerConfig trackerConfig(const TrackOptions& o, const FrameSource& source, std::size_t first) {
  const sequence::Sequence& seq = source.seq;
  std::string intrinsics = o.intrinsics;
  if (intrinsics.empty() && seq.intrinsics) intrinsics = seq.intrinsics->string();
  std::string size = o.size;
  if (!intrinsics.empty() && size.empty() && source.camera)
    size = fmt::format("{}x{}", source.camera->width, source.camera->height);
  if (!intrinsics.empty() && size.empty()) {
    const auto [w, h] = sequence::imageSize(seq.views[first]);
    size = fmt::format("{}x{}", w, h);
  }
  // The sensor file, then the intrinsics (of a PCD sequence without any: estimated from its first cloud).
  TrackerConfig config = o.config.empty() ? TrackerConfig::forRecordedSequence() : TrackerConfig::fromFile(o.config);
  if (!o.sensor.empty()) config.sensor = sensor::loadSensorConfig(o.sensor);
  if (!intrinsics.empty()) {
    config.sensor.camera =
        sensor::StereoCamera::rectified(readIntrinsics(intrinsics, size), config.sensor.camera.baseline_m());
  } else if (source.camera) {
    config.sensor.camera = sensor::StereoCamera::rectified(*source.camera, config.sensor.camera.baseline_m());
  } else if (!seq.views[first].cloud.empty() || !o.bag.empty()) {
    // Clouds without intrinsics: the camera estimated from the first cloud (the sensor file, if any,
    // gives the limits), with no second view to check against.
    const recon::OrganizedCloud cloud = source.load(first, seq.views[first], sensor::PinholeCamera{}, 0.0);
    config.sensor.camera =
        sensor::StereoCamera::rectified(recon::estimateIntrinsics(cloud), config.sensor.camera.baseline_m());
    config.sensor.limits.stereo_check = false;
  } else if (o.sensor.empty() && o.config.empty()) {
    throw Error(fmt::format(
        "{}: no intrinsics.txt in the sequence: give --intrinsics K (and --size), --sensor FILE or --config FILE",
        sequenceName(o)));
  }
  if (!o.policy.empty()) config.update.policy = update::deletionPolicyFromString(o.policy);
  if (!o.registration.params_file.empty()) config.registration = o.registration.params();
  if (o.registration.mode == "off") config.registration.enabled = false;
  config.projector.backend = o.cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
  return config;
}

// --table: the working surface into config (auto: from the first view, seen with the config's
// camera); returns what the report says of it.
std::string setWorkingSurface(const TrackOptions& o, const FrameSource& source, std::size_t first, double depth_scale,
                              TrackerConfig& config) {
  const sequence::View& first_view = source.seq.views[first];
  const sensor::PinholeCamera& cam = config.sensor.camera.left;
  std::string table_note = "none";
  if (o.table == "auto") {
    try {
      config.working_surface = workingSurfaceFromView(source.load(first, first_view, cam, depth_scale),
                                                      first_view.T_world_cam, config.reconstruction, first_view.name);
    } catch (const Error& e) {
      throw e.withContext("--table auto");
    }
    const brep::Plane& p = *config.working_surface->plane;
    table_note =
        fmt::format("auto: the largest horizontal plane of {}, n = ({:.3f}, {:.3f}, {:.3f}), {:.3f} m from the origin",
                    first_view.name, p.normal.x(), p.normal.y(), p.normal.z(), p.offset_m);
  } else if (!o.table.empty()) {
    config.working_surface = workingSurfaceFromFile(o.table);
    table_note = o.table;
  }
  return table_note;
}

// --resume: the tracker's state from --state and the records of the views it holds (into `views`);
// returns the position of the first frame still to run.
std::size_t resumeTrack(const TrackOptions& o, const TrackFrames& frames, const fs::path& out, SceneTracker& tracker,
                        nlohmann::json& views) {
  if (o.state.empty()) throw Error("--resume needs --state FILE");
  tracker.load(o.state);
  views = previousViews(out, tracker.views());
  const std::size_t start = views.empty() ? frames.first : views.back()["frame"].get<std::size_t>() + 1;
  if (start > frames.last) {
    throw Error(fmt::format("--resume: the state holds {} views, more than the {} frames chosen", tracker.views(),
                            frames.last - frames.first));
  }
  fmt::print(stderr, "track: resumed from {} after {} views\n", o.state, tracker.views());
  return start;
}

// views.jsonl: one record a line, appended and flushed (a crash loses at most the line being
// written, which a resume ignores); result.json is written once, at the end.
struct RecordFile {
  fs::path path;
  std::ofstream file;
  void append(const nlohmann::json& v) {
    file << v.dump() << "\n";
    file.flush();
    if (!file) throw Error(fmt::format("{}: cannot write", path.string()), ErrorCode::kInvalidFile);
  }
};

// One view through the tracker: its record in `views` and views.jsonl (a refused view's too), its
// overlay and the world after it under .partial, the state after it with --state, a progress line.
void trackView(const TrackOptions& o, const TrackFrames& frames, const FrameSource& source, std::size_t k,
               const sensor::PinholeCamera& cam, const fs::path& partial, SceneTracker& tracker, nlohmann::json& views,
               RecordFile& records) {
  const sequence::View& view = source.seq.views[k];
  const recon::OrganizedCloud cloud = source.load(k, view, cam, frames.depth_scale);
  const std::size_t world_before = tracker.world().faces().size();
  ViewReport r;
  try {
    r = tracker.integrate(cloud, view.T_world_cam, {}, view.time_s.value_or(static_cast<double>(k)));
  } catch (const Error& e) {
    if (e.code() != ErrorCode::kRefused) throw e.withContext(view.name);
    views.push_back({{"view", tracker.views() + 1}, {"label", view.name}, {"frame", k}, {"refused", e.what()}});
    fmt::print(stderr, "[{}/{}] {}: refused, world kept: {}\n", k - frames.first + 1, frames.last - frames.first,
               view.name, e.what());
    records.append(views.back());
    return;
  }
  nlohmann::json jv = viewJson(r, view, k, world_before);
  jv["depth"] = source.where(k, view);
  // The overlay (over the colour image where there is one) and the world after the view.
  std::vector<std::uint8_t> colour;
  if (!view.color.empty()) {
    int w = 0, h = 0;
    colour = io::readPngRgb(view.color, w, h);
    if (w != cam.width || h != cam.height) {
      throw Error(fmt::format("{}: the colour image is {} x {}, the camera {} x {}", view.color.string(), w, h,
                              cam.width, cam.height),
                  ErrorCode::kInvalidFile);
    }
    fs::copy_file(view.color, partial / "views" / (view.name + ".color.png"), fs::copy_options::overwrite_existing);
  }
  change::writeOverlayPng(r.changes, tracker.lastWorldProjection(), tracker.lastCurrentProjection(),
                          partial / "views" / (view.name + ".overlay.png"), colour.empty() ? nullptr : &colour);
  brep::save(tracker.world(), partial / "worlds" / (view.name + ".world.json"));
  views.push_back(jv);
  records.append(jv);  // before the state: a state never knows of a view its records lack
  if (!o.state.empty()) tracker.save(o.state);
  const auto& c = r.changes;
  fmt::print(stderr,
             "[{}/{}] {}: C {} faces (coverage {:.0f} %), A {} V {} R {} O {}, deleted {}, world {} -> {}, "
             "registration {}, {:.0f} ms\n",
             k - frames.first + 1, frames.last - frames.first, view.name, r.current_faces, 100.0 * r.coverage,
             c.added.size(), c.validated.size(), c.removed.size(), c.occluded.size(), r.update.deleted.size(),
             world_before, r.world_faces,
             r.correction_dropped
                 ? std::string("correction dropped (the depth agrees better at the reported pose)")
                 : fmt::format("{:.1f} mm {:.2f} deg", r.registration.translation_m * 1e3, r.registration.rotation_deg),
             r.timings.total_ms);
}

// result.json in dir: the run's totals and every view's record; returns what it wrote.
nlohmann::json writeResult(const fs::path& dir, const TrackOptions& o, const TrackFrames& frames,
                           const std::string& table_note, const SceneTracker& tracker, const nlohmann::json& views) {
  std::vector<double> total, reconstruct;
  std::size_t deleted = 0, refused = 0;
  for (const auto& v : views) {
    if (v.contains("refused")) {
      ++refused;
      continue;
    }
    total.push_back(v["timings_ms"]["total"].get<double>());
    reconstruct.push_back(v["timings_ms"]["reconstruct"].get<double>());
    deleted += v["deleted"].get<std::size_t>();
  }
  const nlohmann::json result = {{"sequence", sequenceName(o)},
                                 {"frames", {frames.first, frames.last}},
                                 {"table", table_note},
                                 {"projector", tracker.projectorName()},
                                 {"config_json", nlohmann::json::parse(tracker.stateConfigJson())},
                                 {"views_integrated", total.size()},
                                 {"views_refused", refused},
                                 {"deleted_total", deleted},
                                 {"final_world_faces", tracker.world().faces().size()},
                                 {"world_faces", tracker.world().faces().size()},
                                 {"median_view_ms", median(total)},
                                 {"median_reconstruct_ms", median(reconstruct)},
                                 {"views", views}};
  json::writeFileAtomic(dir / "result.json", result.dump(1) + "\n");
  return result;
}

// report.html in dir: the run's facts, its views and the final world.
void writeTrackReport(const fs::path& dir, const TrackOptions& o, const TrackerConfig& config,
                      const std::string& table_note, const SceneTracker& tracker, const nlohmann::json& views,
                      const nlohmann::json& result) {
  report::Page page{fmt::format("facet track: {}", sequenceName(o)),
                    {{"sequence", sequenceName(o)},
                     {"projector", tracker.projectorName()},
                     {"table", table_note},
                     {"registration", config.registration.enabled ? "on" : "off"},
                     {"policy", update::toString(config.update.policy)}},
                    {},
                    {}};
  nlohmann::json last_view = nlohmann::json::object();
  for (const auto& v : views) {
    if (!v.contains("refused")) last_view = v;
  }
  page.track = report::TrackPart{"result.json", "views", report::worldMesh(tracker.world(), last_view)};
  report::write(dir, page, {{"result.json", result}});
}

void runTrack(const TrackOptions& o) {
  const FrameSource source = openSource(o);
  const sequence::Sequence& seq = source.seq;
  const TrackFrames frames = trackFrames(o, source.seq);
  const std::size_t first = frames.first, last = frames.last;
  TrackerConfig config = trackerConfig(o, source, first);
  brep::ObjectDatabase database = o.objects.empty() ? brep::ObjectDatabase{} : brep::ObjectDatabase::load(o.objects);
  config.recognize = !database.empty();
  const sensor::PinholeCamera& cam = config.sensor.camera.left;
  const std::string table_note = setWorkingSurface(o, source, first, frames.depth_scale, config);

  SceneTracker tracker(config, std::move(database));
  const fs::path out(o.out), partial = out / ".partial";
  nlohmann::json views = nlohmann::json::array();
  const std::size_t start = o.resume ? resumeTrack(o, frames, out, tracker, views) : first;
  if (!o.resume) fs::remove_all(partial);  // what a failed run left
  fs::create_directories(partial / "views");
  fs::create_directories(partial / "worlds");
  fmt::print(
      "track {}: {} views ({} of the sequence's {}), camera {} x {} fx {:.1f}, projector {}, table {}, "
      "registration {}, policy {}{}\n",
      sequenceName(o), last - first, first == 0 && last == seq.views.size() ? "all" : fmt::format("{}:{}", first, last),
      seq.views.size(), cam.width, cam.height, cam.fx, tracker.projectorName(), table_note,
      config.registration.enabled ? "on" : "off", update::toString(config.update.policy),
      config.recognize ? fmt::format(", recognition over {} models", o.objects) : "");
  std::fflush(stdout);  // before the progress lines on stderr
  const fs::path records_path = partial / "views.jsonl";
  {
    std::string kept;  // a resumed run's records, as the state knows them
    for (const auto& v : views) kept += v.dump() + "\n";
    json::writeFileAtomic(records_path, kept);
  }
  RecordFile records{records_path, std::ofstream(records_path, std::ios::app)};
  for (std::size_t k = start; k < last; ++k) trackView(o, frames, source, k, cam, partial, tracker, views, records);
  // Done: the outputs move from .partial into DIR, over the previous run's.
  records.file.close();
  fs::remove(records.path);
  brep::save(tracker.world(), partial / "world.json");
  const nlohmann::json result = writeResult(partial, o, frames, table_note, tracker, views);
  writeTrackReport(partial, o, config, table_note, tracker, views, result);
  for (const auto& entry : fs::directory_iterator(partial)) {
    const fs::path dest = out / entry.path().filename();
    if (fs::is_directory(dest)) fs::remove_all(dest);
    fs::rename(entry.path(), dest);
  }
  fs::remove(partial);
  fmt::print(
      "{} views: {} deleted in all, {} refused; world {} faces; median per view {:.1f} ms (reconstruction {:.1f} ms)\n",
      result["views_integrated"].get<std::size_t>(), result["deleted_total"].get<std::size_t>(),
      result["views_refused"].get<std::size_t>(), tracker.world().faces().size(),
      result["median_view_ms"].get<double>(), result["median_reconstruct_ms"].get<double>());
  fmt::print("wrote {0}/result.json, {0}/world.json, {0}/worlds/, {0}/views/{1}\n", o.out,
             o.state.empty() ? "" : fmt::format(" and the state {}", o.state));
  fmt::print("report: {}\n", (out / "report.html").string());
}

}  // namespace

void addTrackCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("track",
                                 "Run a recorded sequence (depth or clouds + the robot's poses) through one tracker; "
                                 "writes result.json, the world after every view, overlays and report.html");
  static TrackOptions o;
  auto* seq_opt = cmd->add_option(
      "sequence", o.sequence,
      "folder of frame-NNNNNN.depth.png (or .pcd) + frame-NNNNNN.pose.txt [+ .color.png, intrinsics.txt], or a "
      "manifest JSON (docs/sequences.md)");
  auto* bag_opt = cmd->add_option("--bag", o.bag,
                                  "a ROS 1 bag instead of a folder: depth images (or clouds) + camera info, the poses "
                                  "from its /tf and /tf_static (docs/ros.md)");
  bag_opt->excludes(seq_opt);
  cmd->add_option("--depth-topic", o.depth_topic, "--bag: sensor_msgs/Image depth topic (16UC1, mono16 or 32FC1)")
      ->capture_default_str();
  cmd->add_option("--cloud-topic", o.cloud_topic,
                  "--bag: sensor_msgs/PointCloud2 topic (organized, camera frame) instead of depth images");
  cmd->add_option("--info-topic", o.info_topic,
                  "--bag: sensor_msgs/CameraInfo topic (default: camera_info beside the image topic)");
  cmd->add_option("--world-frame", o.world_frame, "--bag: the world frame (default: world, else map)");
  cmd->add_option("--camera-frame", o.camera_frame,
                  "--bag: the camera's optical frame (default: the images' frame_id)");
  cmd->add_option("--tf-max-gap", o.tf_max_gap_s,
                  "--bag: a transform sample must lie within this many seconds of each image's stamp")
      ->capture_default_str();
  cmd->add_option("--out", o.out, "output folder")->required();
  cmd->add_option("--config", o.config,
                  "tracker configuration JSON (SceneTracker's file: sensor, change, update, reconstruction, "
                  "registration), e.g. calib/tracker_sr300.json; the options below override it. Default: "
                  "TrackerConfig::forRecordedSequence() (registration up to 80 mm / 8 deg, checked against "
                  "the depth; the depth tolerance widened by the pose's uncertainty)");
  cmd->add_option("--depth-scale", o.depth_scale_m,
                  "metres per depth unit (0.001 for mm, 0.0001 for 0.1 mm; a bag's 16-bit images: 0.001 unless given)");
  cmd->add_option("--intrinsics", o.intrinsics, "3 x 3 matrix K (default: the sequence's intrinsics.txt)");
  cmd->add_option("--size", o.size, "image size WxH for --intrinsics (default: the first frame's)");
  cmd->add_option("--sensor", o.sensor,
                  "sensor file (limits, and the camera without intrinsics), e.g. calib/realsense_sr300.json; "
                  "default: the N10's nominal limits");
  cmd->add_option("--table", o.table,
                  "working surface: a table config JSON (world frame), or 'auto' (the largest horizontal "
                  "plane of the first view)");
  cmd->add_option("--objects", o.objects, "object database folder: turns recognition on");
  cmd->add_option("--policy", o.policy,
                  "deletion policy: paper, removed-only, rings, aging (default: the config's, else paper)");
  cmd->add_option("--frames", o.frames, "A:B, the frames to run (0-based positions, B exclusive)");
  cmd->add_option("--state", o.state, "tracker state file, written after every view (atomically)");
  cmd->add_flag("--resume", o.resume,
                "continue from --state (and the output folder's result.json) where a run stopped");
  cmd->add_flag("--cpu", o.cpu, "project with the CPU reference instead of Vulkan");
  addRegistrationOptions(cmd, o.registration);
  cmd->callback([] { runTrack(o); });
}

}  // namespace facet::app
