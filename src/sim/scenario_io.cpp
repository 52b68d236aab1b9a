// Scenario files (facet.scenario/1): reading and checking them (parseScenario, loadScenario),
// writing them (toJson, saveScenario), and the names of the recogniser kinds and view modes they use.
#include "facet/sim/scenario.hpp"

#include <fmt/format.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "core/json_util.hpp"
#include "facet/core/error.hpp"
#include "sim/pose_error_json.hpp"

namespace facet::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
using nlohmann::json;
namespace fj = facet::json;

double number(const json& j, const char* key, const std::string& ctx) {
  const json& v = fj::field(j, key, ctx);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw Error(fmt::format("{}: '{}' must be a finite number", ctx, key));
  return v.get<double>();
}

Eigen::Vector2d vec2(const json& j, const char* key, const std::string& ctx) {
  const json& v = fj::field(j, key, ctx);
  if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number())
    throw Error(fmt::format("{}: '{}' must be [x, y] in metres", ctx, key));
  return {v[0].get<double>(), v[1].get<double>()};
}

std::vector<std::string> names(const json& j, const char* key, const std::string& ctx) {
  std::vector<std::string> out;
  if (!j.contains(key)) return out;
  const json& v = j.at(key);
  if (!v.is_array()) throw Error(fmt::format("{}: '{}' must be an array of object ids", ctx, key));
  for (const auto& s : v) {
    if (!s.is_string()) throw Error(fmt::format("{}: '{}' must be an array of object ids", ctx, key));
    out.push_back(s.get<std::string>());
  }
  return out;
}

TablePose poseOf(const json& j, const std::string& ctx) {
  return {number(j, "x_m", ctx), number(j, "y_m", ctx), j.contains("yaw_deg") ? number(j, "yaw_deg", ctx) * kDeg : 0.0};
}

json poseJson(const TablePose& p) { return {{"x_m", p.x_m}, {"y_m", p.y_m}, {"yaw_deg", p.yaw_rad / kDeg}}; }

std::string text(const json& j, const char* key, const std::string& ctx) {
  const json& v = fj::field(j, key, ctx);
  if (!v.is_string()) throw Error(fmt::format("{}: '{}' must be a string", ctx, key));
  return v.get<std::string>();
}

bool flag(const json& j, const char* key, const std::string& ctx) {
  const json& v = fj::field(j, key, ctx);
  if (!v.is_boolean()) throw Error(fmt::format("{}: '{}' must be true or false", ctx, key));
  return v.get<bool>();
}

}  // namespace

std::string_view recognizerName(RecognizerKind kind) {
  switch (kind) {
    case RecognizerKind::kFacet:
      return "facet";
    case RecognizerKind::kOracle:
      return "oracle";
  }
  return "?";
}

RecognizerKind parseRecognizerKind(const std::string& name, const std::string& context) {
  for (const auto kind : {RecognizerKind::kFacet, RecognizerKind::kOracle}) {
    if (name == recognizerName(kind)) return kind;
  }
  throw Error(fmt::format("{}: recognizer '{}' is not one of facet, oracle", context, name),
              ErrorCode::kInvalidArgument);
}

std::string_view viewModeName(ViewMode mode) { return mode == ViewMode::kPlanned ? "planned" : "fixed"; }

ViewMode parseViewMode(const std::string& name, const std::string& context) {
  for (const auto mode : {ViewMode::kFixed, ViewMode::kPlanned}) {
    if (name == viewModeName(mode)) return mode;
  }
  throw Error(fmt::format("{}: mode '{}' is not one of fixed, planned", context, name), ErrorCode::kInvalidArgument);
}

namespace {

std::vector<Change> parseChanges(const json& cs, const std::string& ctx) {
  if (!cs.is_array()) throw Error(fmt::format("{}: 'changes' must be an array", ctx));
  std::vector<Change> out;
  for (std::size_t k = 0; k < cs.size(); ++k) {
    const std::string cctx = fmt::format("{}: changes[{}]", ctx, k);
    Change c;
    const std::string op = text(cs[k], "op", cctx);
    if (op == "move") {
      c.op = Change::Op::kMove;
      c.object = text(cs[k], "object", cctx);
      c.pose = poseOf(cs[k], cctx);
      if (cs[k].contains("on")) c.on = text(cs[k], "on", cctx);
    } else if (op == "remove") {
      c.op = Change::Op::kRemove;
      c.object = text(cs[k], "object", cctx);
    } else if (op == "add") {
      c.op = Change::Op::kAdd;
      c.object = text(cs[k], "object", cctx);
      c.model = text(cs[k], "model", cctx);
      c.pose = poseOf(cs[k], cctx);
      if (cs[k].contains("on")) c.on = text(cs[k], "on", cctx);
    } else if (op == "arm") {
      c.op = Change::Op::kArm;
      c.arm_entry_xy = vec2(cs[k], "entry_xy", cctx);
      c.arm_reach_xy = vec2(cs[k], "reach_xy", cctx);
      if (cs[k].contains("height_m")) c.arm_height_m = number(cs[k], "height_m", cctx);
      if (cs[k].contains("arm_shape")) c.arm_shape = parseArmShape(text(cs[k], "arm_shape", cctx), cctx);
      if (cs[k].contains("arm_resting")) c.arm_resting = flag(cs[k], "arm_resting", cctx);
      if (cs[k].contains("arm_holding")) c.arm_holding = text(cs[k], "arm_holding", cctx);
    } else {
      throw Error(fmt::format("{}: op '{}' is not one of move, remove, add, arm", cctx, op));
    }
    out.push_back(c);
  }
  return out;
}

Expectation parseExpectation(const json& e, const std::string& ectx) {
  if (!e.is_object()) throw Error(fmt::format("{}: must be an object", ectx));
  Expectation x;
  x.removed = names(e, "removed", ectx);
  x.occluded = names(e, "occluded", ectx);
  x.validated = names(e, "validated", ectx);
  x.added = names(e, "added", ectx);
  x.arm_added = e.value("arm_added", false);
  x.arm_gone = e.value("arm_gone", false);
  x.nothing_removed = e.value("nothing_removed", false);
  return x;
}

void parseViewPose(const json& jv, ViewSpec& v, const std::string& ctx) {
  if (jv.contains("q_deg")) {
    const json& q = jv["q_deg"];
    if (!q.is_array() || q.size() != 7) throw Error(fmt::format("{}: 'q_deg' must hold 7 joint angles", ctx));
    v.q_rad = Eigen::VectorXd(7);
    for (std::size_t k = 0; k < 7; ++k) {
      if (!q[k].is_number()) throw Error(fmt::format("{}: q_deg[{}] is not a number", ctx, k));
      (*v.q_rad)(static_cast<Eigen::Index>(k)) = q[k].get<double>() * kDeg;
    }
  } else if (jv.contains("eye") && jv.contains("target")) {
    v.eye = fj::toVector3(jv["eye"], ctx + ": eye");
    v.target = fj::toVector3(jv["target"], ctx + ": target");
  } else {
    throw Error(fmt::format("{}: give either 'eye' and 'target' or 'q_deg'", ctx));
  }
}

// One entry of "views". In a planned scenario the entries after the first are steps: the planner
// picks their poses, so they hold only the changes made before them (and a label).
ViewSpec parseView(const json& jv, std::size_t i, bool step, const std::string& ctx) {
  if (!jv.is_object()) throw Error(fmt::format("{}: a view is a JSON object", ctx));
  ViewSpec v;
  v.label = jv.value("label", fmt::format("{}{}", step ? "step" : "view", i));
  if (step) {
    for (const char* key : {"eye", "target", "q_deg", "expect"}) {
      if (jv.contains(key))
        throw Error(
            fmt::format("{}: '{}' does not apply: in a planned scenario (\"mode\": \"planned\") the planner picks "
                        "every view after the first; give only 'changes' here",
                        ctx, key));
    }
  } else {
    parseViewPose(jv, v, ctx);
  }
  if (jv.contains("changes")) v.changes = parseChanges(jv["changes"], ctx);
  if (jv.contains("expect")) v.expect = parseExpectation(jv["expect"], ctx + ": expect");
  return v;
}

Scenario parseScenarioText(const std::string& json_text, const std::string& context) {
  json j;
  try {
    j = json::parse(json_text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for numbers like 1e9999
    throw Error(fmt::format("{}: not valid JSON: {}", context, e.what()));
  }
  if (!j.is_object()) throw Error(fmt::format("{}: a scenario is a JSON object", context));
  if (j.contains("format") && j["format"] != "facet.scenario/1")
    throw Error(fmt::format("{}: format '{}' is not facet.scenario/1", context, j["format"].dump()));
  Scenario s;
  s.name = text(j, "name", context);
  s.description = j.value("description", "");
  if (j.contains("table")) {
    const Eigen::Vector2d size = vec2(j["table"], "size_m", context + ": table");
    if (!(size.minCoeff() > 0)) throw Error(fmt::format("{}: table: size_m must be positive", context));
    s.table = {size.x(), size.y()};
  }
  if (j.contains("robot") && j["robot"].contains("T_world_base"))
    s.T_world_base = fj::toPose(j["robot"]["T_world_base"], context + ": robot.T_world_base");
  if (j.contains("recognizer")) s.recognizer = parseRecognizerKind(text(j, "recognizer", context), context);
  if (j.contains("pose_error")) s.pose_error = detail::parsePoseError(j["pose_error"], context + ": pose_error");
  const json& objects = fj::field(j, "objects", context);
  if (!objects.is_array()) throw Error(fmt::format("{}: 'objects' must be an array", context));
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const std::string ctx = fmt::format("{}: objects[{}]", context, i);
    s.objects.push_back({text(objects[i], "id", ctx), text(objects[i], "model", ctx), poseOf(objects[i], ctx), 0,
                         objects[i].contains("on") ? text(objects[i], "on", ctx) : ""});
  }
  if (j.contains("mode")) s.mode = parseViewMode(text(j, "mode", context), context);
  const json& views = fj::field(j, "views", context);
  if (!views.is_array() || views.empty()) throw Error(fmt::format("{}: 'views' must be a non-empty array", context));
  for (std::size_t i = 0; i < views.size(); ++i) {
    const bool step = s.mode == ViewMode::kPlanned && i > 0;
    s.views.push_back(parseView(views[i], i, step, fmt::format("{}: views[{}]", context, i)));
  }
  return s;
}

}  // namespace

Scenario parseScenario(const std::string& json_text, const std::string& context) {
  try {
    return parseScenarioText(json_text, context);
  } catch (const json::exception& e) {  // a field of the wrong type
    throw Error(fmt::format("{}: {}", context, e.what()));
  }
}

Scenario loadScenario(const std::filesystem::path& path) {
  const json j = fj::readFile(path);  // names the file on a missing file or bad syntax
  return parseScenario(j.dump(), path.string());
}

std::string toJson(const Scenario& s) {
  json j;
  j["format"] = "facet.scenario/1";
  j["name"] = s.name;
  j["description"] = s.description;
  j["table"] = {{"size_m", {s.table.size_x_m, s.table.size_y_m}}};
  if (s.T_world_base) j["robot"] = {{"T_world_base", fj::fromPose(*s.T_world_base)}};
  if (s.recognizer) j["recognizer"] = std::string(recognizerName(*s.recognizer));
  if (s.pose_error) j["pose_error"] = detail::poseErrorJson(*s.pose_error);
  if (s.mode != ViewMode::kFixed) j["mode"] = std::string(viewModeName(s.mode));
  j["objects"] = json::array();
  for (const auto& o : s.objects) {
    json jo = poseJson(o.pose);
    jo["id"] = o.id;
    jo["model"] = o.model;
    if (!o.on.empty()) jo["on"] = o.on;
    j["objects"].push_back(jo);
  }
  j["views"] = json::array();
  for (const auto& v : s.views) {
    json jv;
    jv["label"] = v.label;
    if (v.q_rad) {
      std::vector<double> q;
      for (Eigen::Index k = 0; k < v.q_rad->size(); ++k) q.push_back((*v.q_rad)(k) / kDeg);
      jv["q_deg"] = q;
    } else if (v.eye && v.target) {  // a planned scenario's steps have no pose
      jv["eye"] = fj::fromVector3(*v.eye);
      jv["target"] = fj::fromVector3(*v.target);
    }
    if (!v.changes.empty()) {
      jv["changes"] = json::array();
      for (const auto& c : v.changes) {
        json jc;
        switch (c.op) {
          case Change::Op::kMove:
            jc = poseJson(c.pose);
            jc["op"] = "move";
            jc["object"] = c.object;
            if (!c.on.empty()) jc["on"] = c.on;
            break;
          case Change::Op::kRemove:
            jc = {{"op", "remove"}, {"object", c.object}};
            break;
          case Change::Op::kAdd:
            jc = poseJson(c.pose);
            jc["op"] = "add";
            jc["object"] = c.object;
            jc["model"] = c.model;
            if (!c.on.empty()) jc["on"] = c.on;
            break;
          case Change::Op::kArm:
            jc = {{"op", "arm"},
                  {"entry_xy", {c.arm_entry_xy.x(), c.arm_entry_xy.y()}},
                  {"reach_xy", {c.arm_reach_xy.x(), c.arm_reach_xy.y()}},
                  {"height_m", c.arm_height_m}};
            // Written only when not the default, so files from before these fields read back unchanged.
            if (c.arm_shape != ArmShape::kBoxes) jc["arm_shape"] = std::string(armShapeName(c.arm_shape));
            if (c.arm_resting) jc["arm_resting"] = true;
            if (!c.arm_holding.empty()) jc["arm_holding"] = c.arm_holding;
            break;
        }
        jv["changes"].push_back(jc);
      }
    }
    if (!v.expect.empty()) {
      json e = json::object();
      if (!v.expect.removed.empty()) e["removed"] = v.expect.removed;
      if (!v.expect.occluded.empty()) e["occluded"] = v.expect.occluded;
      if (!v.expect.validated.empty()) e["validated"] = v.expect.validated;
      if (!v.expect.added.empty()) e["added"] = v.expect.added;
      if (v.expect.arm_added) e["arm_added"] = true;
      if (v.expect.arm_gone) e["arm_gone"] = true;
      if (v.expect.nothing_removed) e["nothing_removed"] = true;
      jv["expect"] = e;
    }
    j["views"].push_back(jv);
  }
  return j.dump(2) + "\n";
}

void saveScenario(const Scenario& scenario, const std::filesystem::path& path) {
  fj::writeFileAtomic(path, toJson(scenario));
}

}  // namespace facet::sim
