#include "facet/calib/hand_eye_io.hpp"

#include "core/file_error.hpp"
#include "core/json_util.hpp"
#include "facet/core/error.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>

namespace facet::calib {

namespace {

using json = nlohmann::ordered_json;  // keeps fields in the documented order

constexpr const char* kObservationsFormat = "facet.hand_eye.observations/1";
constexpr const char* kResultFormat = "facet.hand_eye.result/1";

json readJson(const std::string& path, const char* what) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open '{}'", what, path));
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw Error(fmt::format("{} '{}': invalid JSON: {}", what, path, e.what()));
  }
}

// Indented like dump(2), but an array of plain values stays on one line, so that a pose reads as
// four rows and a dot as [u, v] rather than one number per line.
void dumpReadable(const json& j, int level, std::string& out) {
  const std::string pad(static_cast<std::size_t>(2 * (level + 1)), ' ');
  const std::string close_pad(static_cast<std::size_t>(2 * level), ' ');
  if (j.is_object() && !j.empty()) {
    out += "{\n";
    std::size_t k = 0;
    for (auto it = j.begin(); it != j.end(); ++it, ++k) {
      out += pad + json(it.key()).dump() + ": ";
      dumpReadable(it.value(), level + 1, out);
      out += k + 1 < j.size() ? ",\n" : "\n";
    }
    out += close_pad + "}";
  } else if (j.is_array() && !j.empty() &&
             std::any_of(j.begin(), j.end(), [](const json& e) { return e.is_structured(); })) {
    out += "[\n";
    for (std::size_t k = 0; k < j.size(); ++k) {
      out += pad;
      dumpReadable(j[k], level + 1, out);
      out += k + 1 < j.size() ? ",\n" : "\n";
    }
    out += close_pad + "]";
  } else if (j.is_array()) {
    out += "[";
    for (std::size_t k = 0; k < j.size(); ++k) out += (k ? ", " : "") + j[k].dump();
    out += "]";
  } else {
    out += j.dump();
  }
}

void writeJson(const json& j, const std::string& path, const char* what) {
  (void)what;  // writeFileAtomic's errors name the file
  std::string text;
  dumpReadable(j, 0, text);
  facet::json::writeFileAtomic(path, text + "\n");
}

const json& field(const json& obj, const char* key, const std::string& where) {
  if (!obj.is_object() || !obj.contains(key)) throw Error(fmt::format("{}: missing '{}'", where, key));
  return obj[key];
}

double num(const json& obj, const char* key, const std::string& where) {
  const json& v = field(obj, key, where);
  if (!v.is_number()) throw Error(fmt::format("{}: '{}' is not a number", where, key));
  return v.get<double>();
}

int integer(const json& obj, const char* key, const std::string& where) {
  const json& v = field(obj, key, where);
  if (!v.is_number_integer() || v.get<std::int64_t>() < INT32_MIN || v.get<std::int64_t>() > INT32_MAX ||
      (v.is_number_unsigned() && v.get<std::uint64_t>() > INT32_MAX)) {
    throw Error(fmt::format("{}: '{}' is not an integer (of 32 bits)", where, key));
  }
  return v.get<int>();
}

// 4 × 4, row-major: [[r00, r01, r02, tx], [..], [..], [0, 0, 0, 1]], metres.
json poseToJson(const Eigen::Isometry3d& T) {
  json a = json::array();
  for (int r = 0; r < 4; ++r) {
    json row = json::array();
    for (int c = 0; c < 4; ++c) row.push_back(T.matrix()(r, c));
    a.push_back(row);
  }
  return a;
}

// An unseen dot is null.
json dotsToJson(const std::vector<Eigen::Vector2d>& dots, const std::vector<bool>& seen) {
  json a = json::array();
  for (std::size_t k = 0; k < dots.size(); ++k) {
    if (dotSeen(seen, k))
      a.push_back({dots[k].x(), dots[k].y()});
    else
      a.push_back(nullptr);
  }
  return a;
}

std::vector<Eigen::Vector2d> dotsFromJson(const json& a, const std::string& where, std::vector<bool>& seen) {
  if (!a.is_array()) throw Error(fmt::format("{}: dots must be an array of [u, v] (null: not seen)", where));
  std::vector<Eigen::Vector2d> dots;
  seen.assign(a.size(), true);
  for (std::size_t k = 0; k < a.size(); ++k) {
    const json& d = a[k];
    if (d.is_null()) {
      seen[k] = false;
      dots.emplace_back(std::nan(""), std::nan(""));
      continue;
    }
    if (!d.is_array() || d.size() != 2 || !d[0].is_number() || !d[1].is_number())
      throw Error(fmt::format("{}: dot {} is not [u, v] or null (not seen)", where, k));
    dots.emplace_back(d[0].get<double>(), d[1].get<double>());
  }
  if (std::all_of(seen.begin(), seen.end(), [](bool b) { return b; })) seen.clear();
  return dots;
}

// The file keeps its own key names (fx_px, ..., width_px), in this order.
json intrinsicsToJson(const sensor::PinholeCamera& c) {
  return {{"fx_px", c.fx}, {"fy_px", c.fy},       {"cx_px", c.cx},
          {"cy_px", c.cy}, {"width_px", c.width}, {"height_px", c.height}};
}

sensor::PinholeCamera intrinsicsFromJson(const json& j, const std::string& where) {
  sensor::PinholeCamera c;
  c.fx = num(j, "fx_px", where);
  c.fy = num(j, "fy_px", where);
  c.cx = num(j, "cx_px", where);
  c.cy = num(j, "cy_px", where);
  c.width = integer(j, "width_px", where);
  c.height = integer(j, "height_px", where);
  return c;
}

json plateToJson(const DotPlate& p) {
  json j = {{"rows", p.rows},
            {"cols", p.cols},
            {"spacing_m", p.spacing_m},
            {"dot_diameter_m", p.dot_diameter_m},
            {"marker_diameter_m", p.marker_diameter_m},
            {"border_m", p.border_m}};
  if (!p.code.empty()) j["code"] = p.code;
  j["layout"] =
      "dot k = r*cols + c at ((c-(cols-1)/2)*s, (r-(rows-1)/2)*s, 0) in the plate frame; "
      "code row r, character c: 'O' a marker (larger dot), '.' a plain dot";
  return j;
}

DotPlate plateFromJson(const json& j, const std::string& where) {
  DotPlate p;
  p.rows = integer(j, "rows", where);
  p.cols = integer(j, "cols", where);
  p.spacing_m = num(j, "spacing_m", where);
  // Sizes not given scale with the pitch as on the default plate (a file that predates them).
  const DotPlate defaults;
  const double scale = p.spacing_m / defaults.spacing_m;
  p.dot_diameter_m = j.contains("dot_diameter_m") ? num(j, "dot_diameter_m", where) : scale * defaults.dot_diameter_m;
  p.marker_diameter_m =
      j.contains("marker_diameter_m") ? num(j, "marker_diameter_m", where) : scale * defaults.marker_diameter_m;
  p.border_m = j.contains("border_m") ? num(j, "border_m", where) : scale * defaults.border_m;
  // A plate of another size without its own code has none (its dots come from a file, not an image).
  if (j.contains("code")) {
    const json& c = j["code"];
    if (!c.is_array() || !std::all_of(c.begin(), c.end(), [](const json& r) { return r.is_string(); }))
      throw Error(fmt::format("{}: 'code' must be an array of row strings", where));
    p.code = c.get<std::vector<std::string>>();
  } else if (p.rows != defaults.rows || p.cols != defaults.cols) {
    p.code.clear();
  }
  validatePlate(p);
  return p;
}

json robotToJson(const robot::RobotModel& robot) {
  json j;
  j["name"] = robot.name;
  j["convention"] = "dh_standard";
  j["joints"] = json::array();
  for (const robot::DhJoint& d : robot.joints)
    j["joints"].push_back({{"a_m", d.a_m},
                           {"d_m", d.d_m},
                           {"alpha_rad", d.alpha_rad},
                           {"theta_offset_rad", d.theta_offset_rad},
                           {"q_min_rad", d.q_min_rad},
                           {"q_max_rad", d.q_max_rad}});
  return j;
}

robot::RobotModel robotFromJson(const json& j, const std::string& where) {
  const json& joints = field(j, "joints", where);
  if (!joints.is_array()) throw Error(fmt::format("{}: 'joints' must be an array", where));
  robot::RobotModel robot;
  robot.name = j.value("name", std::string("unnamed"));
  for (std::size_t k = 0; k < joints.size(); ++k) {
    const std::string w = fmt::format("{}, joint {}", where, k + 1);
    robot::DhJoint d;
    d.a_m = num(joints[k], "a_m", w);
    d.d_m = num(joints[k], "d_m", w);
    d.alpha_rad = num(joints[k], "alpha_rad", w);
    d.theta_offset_rad = joints[k].contains("theta_offset_rad") ? num(joints[k], "theta_offset_rad", w) : 0.0;
    d.q_min_rad = num(joints[k], "q_min_rad", w);
    d.q_max_rad = num(joints[k], "q_max_rad", w);
    robot.joints.push_back(d);
  }
  robot::validateRobotModel(robot);
  return robot;
}

const char* lossName(RobustLoss l) {
  switch (l) {
    case RobustLoss::kNone:
      return "none";
    case RobustLoss::kHuber:
      return "huber";
    case RobustLoss::kCauchy:
      return "cauchy";
  }
  return "unknown";
}

}  // namespace

DotPlate loadPlate(const std::string& path) {
  return core::asFileError([&] { return plateFromJson(readJson(path, "plate"), fmt::format("plate '{}'", path)); });
}

void savePlate(const DotPlate& plate, const std::string& path) { writeJson(plateToJson(plate), path, "plate"); }

namespace {

HandEyeObservations observationsFromJson(const json& j, const std::string& where) {
  if (!j.is_object()) throw Error(fmt::format("{}: the document must be a JSON object", where));
  if (j.contains("format") && j["format"] != kObservationsFormat)
    throw Error(fmt::format("{}: format '{}' is not '{}'", where, j["format"].dump(), kObservationsFormat));
  HandEyeObservations obs;
  if (j.contains("robot")) obs.robot = robotFromJson(j["robot"], where + ", robot");
  if (j.contains("camera")) {
    const json& c = j["camera"];
    obs.camera.left = intrinsicsFromJson(field(c, "left", where + ", camera"), where + ", camera.left");
    obs.camera.right = c.contains("right") ? intrinsicsFromJson(c["right"], where + ", camera.right") : obs.camera.left;
    if (c.contains("T_left_right"))
      obs.camera.T_left_right = facet::json::poseFromJson(c["T_left_right"], where + ", camera.T_left_right");
  }
  obs.plate = plateFromJson(field(j, "plate", where), where + ", plate");
  const json& views = field(j, "views", where);
  if (!views.is_array()) throw Error(fmt::format("{}: 'views' must be an array", where));
  for (std::size_t v = 0; v < views.size(); ++v) {
    const std::string w = fmt::format("{}, view {}", where, v);
    const json& jv = views[v];
    const json& q = field(jv, "q_rad", w);
    if (!q.is_array()) throw Error(fmt::format("{}: 'q_rad' must be an array", w));
    HandEyeView view;
    view.q_rad.resize(static_cast<Eigen::Index>(q.size()));
    for (std::size_t i = 0; i < q.size(); ++i) {
      if (!q[i].is_number()) throw Error(fmt::format("{}: joint {} is not a number", w, i + 1));
      view.q_rad[static_cast<Eigen::Index>(i)] = q[i].get<double>();
    }
    view.dots_left_px = dotsFromJson(field(jv, "dots_left_px", w), w + ", dots_left_px", view.seen_left);
    if (jv.contains("dots_right_px"))
      view.dots_right_px = dotsFromJson(jv["dots_right_px"], w + ", dots_right_px", view.seen_right);
    obs.views.push_back(std::move(view));
  }
  if (j.contains("ground_truth")) {
    const json& g = j["ground_truth"];
    HandEyeGroundTruth truth;
    truth.T_flange_cam = facet::json::poseFromJson(field(g, "T_flange_cam", where + ", ground_truth"),
                                                   where + ", ground_truth.T_flange_cam");
    if (g.contains("T_base_plate"))
      truth.T_base_plate = facet::json::poseFromJson(g["T_base_plate"], where + ", ground_truth.T_base_plate");
    if (g.contains("corrupted_views")) {
      const json& cv = g["corrupted_views"];
      if (!cv.is_array()) throw Error(fmt::format("{}: 'corrupted_views' must be an array of view indices", where));
      for (const json& k : cv) {
        if (!k.is_number_unsigned() || k.get<std::uint64_t>() > INT32_MAX) {
          throw Error(fmt::format("{}: 'corrupted_views' holds {}, not a view index", where, k.dump().substr(0, 40)));
        }
        truth.corrupted_views.push_back(k.get<int>());
      }
    }
    obs.ground_truth = truth;
  }
  return obs;
}

}  // namespace

HandEyeObservations parseObservations(const std::string& json_text, const std::string& context) {
  const std::string where = fmt::format("observations {}", context);
  return core::asFileError([&] {
    try {
      return observationsFromJson(json::parse(json_text), where);
    } catch (const json::exception& e) {
      throw Error(fmt::format("{}: {}", where, e.what()), ErrorCode::kInvalidFile);
    }
  });
}

HandEyeObservations loadObservations(const std::string& path) {
  return core::asFileError([&] {
    const json j = readJson(path, "observations");
    const std::string where = fmt::format("observations '{}'", path);
    try {
      return observationsFromJson(j, where);
    } catch (const json::exception& e) {
      throw Error(fmt::format("{}: {}", where, e.what()), ErrorCode::kInvalidFile);
    }
  });
}

namespace {

json observationsToJson(const HandEyeObservations& obs) {
  json j;
  j["format"] = kObservationsFormat;
  j["robot"] = robotToJson(obs.robot);
  j["camera"] = {{"left", intrinsicsToJson(obs.camera.left)},
                 {"right", intrinsicsToJson(obs.camera.right)},
                 {"T_left_right", poseToJson(obs.camera.T_left_right)}};
  j["plate"] = plateToJson(obs.plate);
  j["views"] = json::array();
  for (const HandEyeView& v : obs.views) {
    json jv;
    jv["q_rad"] = std::vector<double>(v.q_rad.data(), v.q_rad.data() + v.q_rad.size());
    jv["dots_left_px"] = dotsToJson(v.dots_left_px, v.seen_left);
    if (!v.dots_right_px.empty()) jv["dots_right_px"] = dotsToJson(v.dots_right_px, v.seen_right);
    j["views"].push_back(jv);
  }
  if (obs.ground_truth) {
    j["ground_truth"] = {{"T_flange_cam", poseToJson(obs.ground_truth->T_flange_cam)},
                         {"T_base_plate", poseToJson(obs.ground_truth->T_base_plate)},
                         {"corrupted_views", obs.ground_truth->corrupted_views}};
  }
  return j;
}

}  // namespace

std::string toJson(const HandEyeObservations& obs) {
  std::string text;
  dumpReadable(observationsToJson(obs), 0, text);
  return text + "\n";
}

void saveObservations(const HandEyeObservations& obs, const std::string& path) {
  writeJson(observationsToJson(obs), path, "observations");
}

namespace {

json resultToJson(const HandEyeResult& r, const HandEyeParams& params, const std::vector<ImageResidual>& images) {
  json j;
  j["format"] = kResultFormat;
  j["T_flange_cam"] = poseToJson(r.T_flange_cam);
  j["T_base_plate"] = poseToJson(r.T_base_plate);
  j["T_flange_cam_closed_form"] = poseToJson(r.T_flange_cam_closed_form);
  j["closed_form_method"] = "Park-Martin 1994, all view pairs";
  json unc;
  unc["valid"] = r.covariance_valid;
  unc["sigma_rot_deg"] = {r.sigma_rot_deg.x(), r.sigma_rot_deg.y(), r.sigma_rot_deg.z()};
  unc["sigma_trans_mm"] = {r.sigma_trans_mm.x(), r.sigma_trans_mm.y(), r.sigma_trans_mm.z()};
  unc["sigma_rot_total_deg"] = r.sigma_rot_total_deg;
  unc["sigma_trans_total_mm"] = r.sigma_trans_total_mm;
  json cov = json::array();
  for (int a = 0; a < 6; ++a) {
    json row = json::array();
    for (int b = 0; b < 6; ++b) row.push_back(r.covariance_T_flange_cam(a, b));
    cov.push_back(row);
  }
  unc["covariance_6x6"] = cov;
  unc["covariance_order"] = "rx ry rz [rad, R = exp(r) R_hat] tx ty tz [m], row-major";
  j["uncertainty"] = unc;
  j["rms_px"] = r.rms_px;
  j["rms_px_per_view"] = r.rms_px_per_view;
  j["outlier_views"] = r.outlier_views;
  j["num_views"] = r.num_views;
  if (params.estimate_joint_offsets)
    j["joint_offsets_rad"] =
        std::vector<double>(r.joint_offsets_rad.data(), r.joint_offsets_rad.data() + r.joint_offsets_rad.size());
  j["solver"] = {{"iterations", r.iterations}, {"time_ms", r.solve_time_ms}};
  j["params"] = {{"loss", lossName(params.loss)},
                 {"loss_scale_px", params.loss_scale_px},
                 {"use_right_camera", params.use_right_camera},
                 {"estimate_joint_offsets", params.estimate_joint_offsets},
                 {"outlier_rms_min_px", params.outlier_rms_min_px},
                 {"outlier_rms_factor", params.outlier_rms_factor},
                 {"max_iterations", params.max_iterations}};
  if (!images.empty()) {
    auto finite = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
    j["images"] = json::array();
    for (const ImageResidual& i : images)
      j["images"].push_back({{"view", i.view},
                             {"camera", i.camera},
                             {"file", i.file},
                             {"detected", i.detected},
                             {"used", i.used},
                             {"rejection", i.rejection},
                             {"message", i.message},
                             {"dots_seen", i.dots_seen},
                             {"grid_rms_px", finite(i.grid_rms_px)},
                             {"reprojection_rms_px", finite(i.reprojection_rms_px)}});
  }
  return j;
}

}  // namespace

std::string toJson(const HandEyeResult& r, const HandEyeParams& params, const std::vector<ImageResidual>& images) {
  std::string text;
  dumpReadable(resultToJson(r, params, images), 0, text);
  return text + "\n";
}

void saveHandEyeResult(const HandEyeResult& r, const HandEyeParams& params, const std::string& path,
                       const std::vector<ImageResidual>& images) {
  writeJson(resultToJson(r, params, images), path, "hand-eye result");
}

}  // namespace facet::calib
