// report.html (report_html.hpp): the folder's JSON files as tables, the views' pictures, inline SVG
// plots, and the final world model in a small WebGL view (src/app/report/viewer.js).
#include "app/report_html.hpp"
#include "app/report_parts.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>

#include "app/report_assets.hpp"
#include "core/json_util.hpp"
#include "facet/brep/geometry.hpp"
#include "facet/core/error.hpp"
#include "facet/version.hpp"

namespace facet::app::report {

std::string escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

namespace {

using nlohmann::json;

}  // namespace

// ---- cells and tables (report_parts.hpp) --------------------------------------------------------

// A key as RFC 6901 writes it in a pointer ("~" and "/" escaped).
std::string pointerToken(std::string_view key) {
  std::string out;
  for (const char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}

std::vector<std::string> ordered(const Ref& r, std::initializer_list<const char*> first) {
  std::vector<std::string> out;
  for (const char* k : first) {
    if (r.has(k)) out.emplace_back(k);
  }
  for (const auto& k : r.keys()) {
    if (std::find(out.begin(), out.end(), k) == out.end()) out.push_back(k);
  }
  return out;
}

// A number as the file holds it (integers whole, others to `decimals`; an array or object: its size;
// null: "never"), tagged with where it comes from.
std::string num(const Ref& r, int decimals) {
  const json& v = *r;
  std::string text;
  if (v.is_null())
    text = "never";
  else if (v.is_boolean())
    text = v.get<bool>() ? "yes" : "no";
  else if (v.is_number_integer())
    text = v.dump();
  else if (v.is_number())
    text = fmt::format("{:.{}f}", v.get<double>(), decimals);
  else if (v.is_array() || v.is_object())
    text = std::to_string(v.size());
  else
    throw Error(fmt::format("report: {} is not a number", r.source()));
  return fmt::format(R"(<span class="n" data-json="{}">{}</span>)", escape(r.source()), text);
}

std::string text(const Ref& r) { return escape(r.str()); }

std::string verdictHtml(bool passed) {
  return passed ? R"(<span class="pass">PASS</span>)" : R"(<span class="fail">FAIL</span>)";
}

// A table; the cells are HTML already (num, text, escape), the headings plain text.
std::string table(const std::vector<std::string>& head, const std::vector<std::vector<std::string>>& rows,
                  std::string_view caption) {
  std::string s = "<table>";
  if (!caption.empty()) s += "<caption>" + escape(caption) + "</caption>";
  s += "<thead><tr>";
  for (const auto& h : head) s += "<th>" + escape(h) + "</th>";
  s += "</tr></thead><tbody>";
  for (const auto& row : rows) {
    s += "<tr>";
    for (const auto& cell : row) s += "<td>" + cell + "</td>";
    s += "</tr>";
  }
  return s + "</tbody></table>\n";
}

// Percent-encodes a relative path for an href or src, segment by segment.
std::string urlPath(const std::filesystem::path& path) {
  std::string out;
  for (const unsigned char c : path.generic_string()) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~' || c == '/')
      out += static_cast<char>(c);
    else
      out += fmt::format("%{:02X}", c);
  }
  return out;
}

// Anchors: letters, digits and '-' only, so they need no escaping anywhere.
std::string anchor(std::string_view prefix, std::string_view name) {
  std::string out(prefix);
  for (const unsigned char c : name) out += std::isalnum(c) ? static_cast<char>(c) : '-';
  return out;
}

namespace {

// ---- one scenario -----------------------------------------------------------------------------

// "b 6, table 3": who the faces of a set belong to, by the owners map of the record.
std::string ownersOf(const Ref& ids, const Ref& owners) {
  std::map<std::string, int> by;
  for (const auto& id : ids.items()) {
    const std::string key = id->dump();
    ++by[owners.has(key) ? owners[key].str() : "?"];
  }
  std::string s;
  for (const auto& [owner, n] : by) s += fmt::format("{}{} {}", s.empty() ? "" : ", ", owner, n);
  return escape(s);
}

std::string idList(const Ref& ids) {
  std::string s;
  for (const auto& id : ids.items()) s += fmt::format("{}{}", s.empty() ? "" : " ", id->dump());
  return "<span class=\"ids\">" + escape(s) + "</span>";
}

std::string chosenBy(const Ref& v) {
  if (!v.has("planned")) return "listed";
  return (*v["planned"])["random"].get<bool>() ? "random " + text(v["planned"]["candidate"])
                                               : "planned " + text(v["planned"]["candidate"]);
}

// One row per view: what it saw and did, the times.
std::string viewsTable(const Ref& views, const std::string& prefix) {
  std::vector<std::vector<std::string>> rows;
  for (const auto& v : views.items()) {
    const std::string a = anchor(prefix + "-v", v->at("view").dump() + "-" + v["label"].str());
    rows.push_back({fmt::format(R"(<a href="#{}">{}</a>)", a, num(v["view"])), text(v["label"]), chosenBy(v),
                    num(v["cloud_points"]), num(v["current_faces"]), num(v["added"]), num(v["validated"]),
                    num(v["removed"]), num(v["occluded"]), num(v["deleted"]), num(v["false_removals"]),
                    num(v["ghost_faces"]), num(v["world_faces_before"]) + " → " + num(v["world_faces_after"]),
                    num(v["timings_ms"]["pipeline"]),
                    v["failures"]->empty() ? "met" : "<span class=\"fail\">" + num(v["failures"]) + " unmet</span>"});
  }
  return table({"view", "label", "chosen by", "points", "C faces", "A", "V", "R", "O", "deleted", "false removals",
                "ghost faces", "world faces", "pipeline ms", "expectations"},
               rows);
}

// The four pictures of a view, or what stands in for them.
std::string pictureStrip(const ScenarioPart& part, const Ref& v, const std::filesystem::path& dir) {
  static const std::pair<const char*, const char*> kinds[] = {
      {"cloud", "simulated cloud (near bright; dark red: not measured)"},
      {"world_before", "world model before: φ(W), one colour per face"},
      {"overlay", "overlay: validated green, added blue, removed red, occluded dark grey, explained light grey"},
      {"world_after", "world model after the update"}};
  if (part.pictures.empty()) return "<p class=\"muted\">No pictures: " + escape(part.no_pictures_hint) + "</p>\n";
  std::string s = "<div class=\"strip\">";
  for (const auto& [kind, caption] : kinds) {
    const std::filesystem::path rel =
        part.pictures / fmt::format("{}_{}_{}.png", v->at("view").get<std::uint32_t>(), v["label"].str(), kind);
    if (std::filesystem::exists(dir / rel)) {
      s += fmt::format(
          R"(<figure><a href="{0}"><img src="{0}" alt="{1}" width="752" height="480" loading="lazy"></a><figcaption>{1}</figcaption></figure>)",
          urlPath(rel), escape(caption));
    } else {
      s += fmt::format(R"(<figure><div class="nopic">{} not written</div><figcaption>{}</figcaption></figure>)",
                       escape(rel.generic_string()), escape(caption));
    }
  }
  return s + "</div>\n";
}

// Where the camera was: its centre and optical axis in the world (columns of T_world_cam), the joints.
std::string poseHtml(const Ref& v) {
  const Ref T = v["T_world_cam"];
  std::string q;
  for (const auto& a : v["q_deg"].items()) q += fmt::format("{}{}", q.empty() ? "" : ", ", num(a, 1));
  return fmt::format("<p>camera at ({}, {}, {}) m, looking along ({}, {}, {}); joints ({}) deg</p>\n", num(T[0][3], 3),
                     num(T[1][3], 3), num(T[2][3], 3), num(T[0][2], 2), num(T[1][2], 2), num(T[2][2], 2), q);
}

std::string setsTable(const Ref& v) {
  std::vector<std::vector<std::string>> rows;
  const std::pair<const char*, const char*> sets[] = {{"added", "A: added (current faces)"},
                                                      {"validated", "V: validated"},
                                                      {"removed", "R: removed"},
                                                      {"occluded", "O: occluded"}};
  for (const auto& [key, name] : sets) {
    const Ref owners = v[std::string(key) == "added" ? "owners_current" : "owners_world"];
    rows.push_back({escape(name), num(v[key]), ownersOf(v[key], owners), idList(v[key])});
  }
  return table({"set", "faces", "owners (bookkeeping)", "face IDs"}, rows, "the four sets");
}

std::string deletionsHtml(const Ref& v) {
  std::string s;
  const Ref owners = v["owners_world"];
  std::vector<std::vector<std::string>> rows;
  for (const auto& d : v["deletions"].items()) {
    const std::string id = d->at("face").dump();
    rows.push_back({num(d["face"]), owners.has(id) ? text(owners[id]) : "?", text(d["rule"]),
                    d.has("hypothesis") ? num(d["hypothesis"]) : ""});
  }
  s += "<h4>deleted: " + num(v["deletions"]) + " faces</h4>\n";
  if (!rows.empty()) s += table({"face", "owner", "rule", "hypothesis"}, rows, "which, and by which rule");
  rows.clear();
  for (const auto& f : v["false_removals"].items())
    rows.push_back({num(f["face"]), text(f["owner"]), text(f["rule"]), num(f["area_m2"], 4), num(f["share"], 2)});
  if (!rows.empty())
    s += table({"face", "owner", "rule", "area m²", "owner's pixel share"}, rows,
               "false removals (the owner is still there)");
  rows.clear();
  for (const auto& f : v["not_inserted"].items()) rows.push_back({num(f["face"]), text(f["why"])});
  if (!rows.empty()) s += table({"current face", "why"}, rows, "added faces the update left out");
  return s;
}

std::string hypothesesHtml(const Ref& v) {
  const Ref r = v["recognition"];
  std::string s = fmt::format(
      "<h4>hypotheses after the view</h4><p>{} hypotheses ({} right), precision {}, recall {} "
      "({} of {} recognisable found)</p>",
      num(r["hypotheses"]), num(r["right"]), num(r["precision"], 2), num(r["recall"], 2), num(r["found"]),
      num(r["recognisable"]));
  if (v["recognitions"]->empty()) return s + "\n";
  s += "<ul>";
  for (const auto& line : v["recognitions"].items()) s += "<li>" + text(line) + "</li>";
  return s + "</ul>\n";
}

std::string tallyTable(const Ref& v) {
  static const char* const kKeys[] = {
      "in_view", "in_view_removed", "in_view_validated", "in_view_occluded", "removed", "current", "added", "explained",
      "after"};
  std::vector<std::vector<std::string>> rows;
  const Ref tally = v["tally"];
  for (const auto& owner : tally.keys()) {
    std::vector<std::string> row{escape(owner)};
    for (const char* k : kKeys) row.push_back(num(tally[owner][k]));
    rows.push_back(row);
  }
  std::string s = table({"owner", "in view", "in view: R", "in view: V", "in view: O", "in R", "current", "current: A",
                         "explained", "after"},
                        rows, "per owner (what the expectations are judged on)");
  if (v["failures"]->empty()) return s + "<p class=\"pass\">expectations met (or none set)</p>\n";
  s += "<ul class=\"fail\">";
  for (const auto& f : v["failures"].items()) s += "<li>" + text(f) + "</li>";
  return s + "</ul>\n";
}

std::string timingsTable(const Ref& t) {
  std::vector<std::string> head, row;
  for (const auto& stage : ordered(t, kStages)) {
    head.push_back(stage);
    row.push_back(num(t[stage]));
  }
  return table(head, {row}, "stage times, ms");
}

// The planner's reasons for a planned view: the chosen candidate's score terms and the plan.
std::string plannedHtml(const Ref& v) {
  if (!v.has("planned")) return {};
  const Ref p = v["planned"];
  if ((*p)["random"].get<bool>())
    return fmt::format("<p>Drawn at random among the candidates: {} (#{}).</p>\n", text(p["candidate"]),
                       num(p["candidate_index"]));
  std::vector<std::string> head, row;
  for (const auto& term :
       ordered(p["score"], {"waiting", "unrecognised", "predicted", "unseen_table", "stale", "travel", "total"})) {
    head.push_back(term);
    row.push_back(num(p["score"][term], 3));
  }
  std::string s = fmt::format(
      "<p>Chosen by the view planner: {} (#{}), because: {}{}.</p>\n", text(p["candidate"]), num(p["candidate_index"]),
      text(p["reason"]),
      (*p)["stop_overruled"].get<bool>() ? " (the plan said stop; taken as changes were still to come)" : "");
  s += table(head, {row}, "score terms (weighted; total = sum − travel)");
  s += table({"waiting faces", "unrecognised faces", "predicted faces", "stale faces", "unseen table share",
              "render ms", "score ms"},
             {{num(p["waiting_faces"]), num(p["unrecognised_faces"]), num(p["predicted_faces"]), num(p["stale_faces"]),
               num(p["unseen_table_share"], 2), num(p["plan_ms"]["render"]), num(p["plan_ms"]["score"])}},
             "the plan");
  return s;
}

std::string viewArticle(const ScenarioPart& part, const Ref& v, const std::string& prefix,
                        const std::filesystem::path& dir) {
  const std::string a = anchor(prefix + "-v", v->at("view").dump() + "-" + v["label"].str());
  std::string s =
      fmt::format("<article class=\"view\" id=\"{}\"><h3>view {}: {} <span class=\"muted\">({})</span></h3>\n", a,
                  num(v["view"]), text(v["label"]), chosenBy(v));
  s += pictureStrip(part, v, dir);
  s += poseHtml(v);
  s += plannedHtml(v);
  s += "<div class=\"cols\"><div>" + setsTable(v) + deletionsHtml(v) + "</div><div>" + tallyTable(v) +
       timingsTable(v["timings_ms"]) + "</div></div>\n";
  s += hypothesesHtml(v);
  return s + "</article>\n";
}

// The final world in the WebGL view; the mesh rides along as JSON ("<" written as \u003c so no
// string in it can close the script element).
std::string viewerHtml(const json& mesh, const std::string& id) {
  std::string data;
  for (const char c : mesh.dump()) data += c == '<' ? std::string("\\u003c") : std::string(1, c);
  return fmt::format(R"(<div class="viewer" data-mesh="{0}"><canvas width="640" height="400"></canvas>
<div>colour by <select><option value="class">the last view's set</option><option value="owner">owner (bookkeeping)</option></select>
<span class="status">The 3D view needs JavaScript and WebGL.</span></div><div class="legend"></div></div>
<script type="application/json" id="{0}">{1}</script>
)",
                     id, data);
}

std::string scenarioSection(const ScenarioPart& part, const Ref& rec, std::size_t index,
                            const std::filesystem::path& dir) {
  const std::string prefix = anchor("s-", rec["name"].str());
  const Ref views = rec["views"];
  const Ref r = rec["recognition"];
  std::string s = fmt::format("<section id=\"{}\"><h2>Scenario {}: {}</h2>\n", prefix, text(rec["name"]),
                              verdictHtml((*rec)["passed"].get<bool>()));
  if (!part.description.empty()) s += "<p>" + escape(part.description) + "</p>\n";
  s += fmt::format(
      "<p>{} views, recogniser {}; final world {} faces. Recognition over the views: precision {}, recall {}, "
      "pose error {} mm {} deg.{}</p>\n",
      num(views), text(rec["recognizer"]), num(rec["final_world_faces"]), num(r["precision"], 2), num(r["recall"], 2),
      num(r["mean_translation_error_mm"]), num(r["mean_rotation_error_deg"]),
      rec.has("stopped") ? " Stopped: " + text(rec["stopped"]) + "." : "");
  s += viewsTable(views, prefix);
  s += "<h3>The final world model</h3>\n" + viewerHtml(part.world_mesh, fmt::format("mesh-{}", index));
  for (const auto& v : views.items()) s += viewArticle(part, v, prefix, dir);
  return s + "</section>\n";
}

// ---- a tracked sequence (facet track) -----------------------------------------------------------

std::string trackViewsTable(const Ref& views) {
  std::vector<std::vector<std::string>> rows;
  for (const auto& v : views.items()) {
    const std::string a = anchor("t-v", v->at("view").dump() + "-" + v["label"].str());
    if (v.has("refused")) {
      rows.push_back({num(v["view"]), text(v["label"]),
                      "<span class=\"fail\">refused: " + text(v["refused"]) + "</span>", "", "", "", "", "", "", "", "",
                      ""});
      continue;
    }
    rows.push_back(
        {fmt::format(R"(<a href="#{}">{}</a>)", a, num(v["view"])), text(v["label"]), num(v["current_faces"]),
         num(v["coverage"], 2), num(v["added"]), num(v["validated"]), num(v["removed"]), num(v["occluded"]),
         num(v["deleted"]), num(v["world_faces_before"]) + " → " + num(v["world_faces_after"]),
         num(v["registration"]["translation_mm"], 2) + " mm / " + num(v["registration"]["rotation_deg"], 3) + "°",
         num(v["timings_ms"]["total"])});
  }
  return table({"view", "frame", "C faces", "coverage", "A", "V", "R", "O", "deleted", "world faces",
                "registration correction", "total ms"},
               rows);
}

std::string trackViewArticle(const Ref& v, const std::filesystem::path& dir) {
  const std::string label = v["label"].str();
  const std::string a = anchor("t-v", v->at("view").dump() + "-" + label);
  std::string s =
      fmt::format("<article class=\"view\" id=\"{}\"><h3>view {}: {}</h3>\n", a, num(v["view"]), text(v["label"]));
  static const std::pair<const char*, const char*> kinds[] = {
      {"color", "the colour image"},
      {"overlay", "overlay: validated green, added blue, removed red, occluded dark grey, explained light grey"}};
  s += "<div class=\"strip\">";
  for (const auto& [kind, caption] : kinds) {
    const std::filesystem::path rel = std::filesystem::path("views") / fmt::format("{}.{}.png", label, kind);
    if (std::filesystem::exists(dir / rel)) {
      s += fmt::format(
          R"(<figure><a href="{0}"><img src="{0}" alt="{1}" loading="lazy"></a><figcaption>{1}</figcaption></figure>)",
          urlPath(rel), escape(caption));
    } else {
      s += fmt::format(
          R"(<figure><div class="nopic">{} not written (no such image in the sequence)</div><figcaption>{}</figcaption></figure>)",
          escape(rel.generic_string()), escape(caption));
    }
  }
  s += "</div>\n";
  const Ref T = v["T_world_cam_integrated"];
  s += fmt::format(
      "<p>camera at ({}, {}, {}) m, looking along ({}, {}, {}) after registration ({}); "
      "{} of the view's faces matched the world.</p>\n",
      num(T[0][3], 3), num(T[1][3], 3), num(T[2][3], 3), num(T[0][2], 2), num(T[1][2], 2), num(T[2][2], 2),
      (*v["registration"]["used"]).get<bool>() ? "used" : "not used", num(v["registration"]["matched_faces"]));
  std::vector<std::vector<std::string>> rows;
  const std::pair<const char*, const char*> sets[] = {{"added", "A: added (current faces)"},
                                                      {"validated", "V: validated"},
                                                      {"removed", "R: removed"},
                                                      {"occluded", "O: occluded"}};
  for (const auto& [key, name] : sets) rows.push_back({escape(name), num(v[key]), idList(v[key])});
  std::string sets_html = table({"set", "faces", "face IDs"}, rows, "the four sets");
  rows.clear();
  for (const auto& d : v["deletions"].items())
    rows.push_back({num(d["face"]), text(d["rule"]), d.has("hypothesis") ? num(d["hypothesis"]) : ""});
  sets_html += "<h4>deleted: " + num(v["deletions"]) + " faces</h4>\n";
  if (!rows.empty()) sets_html += table({"face", "rule", "hypothesis"}, rows, "which, and by which rule");
  std::vector<std::string> head, row;
  for (const auto& stage :
       ordered(v["timings_ms"], {"reconstruct", "register", "project", "classify", "update", "recognize", "total"})) {
    head.push_back(stage);
    row.push_back(num(v["timings_ms"][stage]));
  }
  s += "<div class=\"cols\"><div>" + sets_html + "</div><div>" + table(head, {row}, "stage times, ms") +
       "</div></div>\n";
  return s + "</article>\n";
}

std::string trackSection(const TrackPart& part, const Ref& result, const std::filesystem::path& dir) {
  const Ref views = result[part.views];
  std::string s = "<section id=\"sequence\"><h2>The sequence</h2>\n";
  s += fmt::format(
      "<p>{} views integrated, {} refused; {} faces deleted in all; final world {} faces. Median per view {} ms "
      "(reconstruction {} ms).</p>\n",
      num(result["views_integrated"]), num(result["views_refused"]), num(result["deleted_total"]),
      num(result["final_world_faces"]), num(result["median_view_ms"]), num(result["median_reconstruct_ms"]));
  s += trackViewsTable(views);
  s += "<h3>The final world model</h3>\n" + viewerHtml(part.world_mesh, "mesh-track");
  for (const auto& v : views.items()) {
    if (!v.has("refused")) s += trackViewArticle(v, dir);
  }
  return s + "</section>\n";
}

// ---- a calibration from images (facet calibrate --images) ---------------------------------------

std::string calibrationSection(const CalibrationPart& part, const Ref& result, const std::filesystem::path& dir) {
  const Ref images = result[part.images];
  std::string s = "<section id=\"calibration\"><h2>The calibration</h2>\n";
  const Ref T = result["T_flange_cam"];
  s += fmt::format(
      "<p>X = T_flange_cam: translation ({}, {}, {}) m; 1-σ {}° / {} mm (RMS size); RMS reprojection {} px over "
      "{} views.</p>\n",
      num(T[0][3], 5), num(T[1][3], 5), num(T[2][3], 5), num(result["uncertainty"]["sigma_rot_total_deg"], 5),
      num(result["uncertainty"]["sigma_trans_total_mm"], 4), num(result["rms_px"], 3), num(result["num_views"]));
  std::vector<std::vector<std::string>> rows;
  for (const auto& i : images.items()) {
    const bool ok = (*i["detected"]).get<bool>();
    const std::string a = anchor("c-", i["view"].str() + "-" + i["camera"].str());
    rows.push_back({fmt::format(R"(<a href="#{}">{}</a>)", a, text(i["view"])), text(i["camera"]), text(i["file"]),
                    ok ? "detected" : "<span class=\"fail\">" + text(i["rejection"]) + "</span>", num(i["dots_seen"]),
                    i->at("grid_rms_px").is_null() ? "" : num(i["grid_rms_px"], 3),
                    i->at("reprojection_rms_px").is_null() ? "" : num(i["reprojection_rms_px"], 3),
                    text(i["message"])});
  }
  s += table({"pose", "camera", "file", "plate", "dots", "grid RMS px", "reprojection RMS px", "why not"}, rows,
             "every image: the plate found or why not, and its dots through the calibrated chain");
  s += "<div class=\"strip\">";
  for (const auto& i : images.items()) {
    const std::filesystem::path rel =
        std::filesystem::path("images") / fmt::format("{}.{}.png", i["view"].str(), i["camera"].str());
    const std::string caption = fmt::format(
        "{} {}: {}", i["view"].str(), i["camera"].str(),
        (*i["detected"]).get<bool>() ? "detected dots circled (markers larger, dot 0 red)" : i["rejection"].str());
    if (std::filesystem::exists(dir / rel))
      s += fmt::format(
          R"(<figure id="{2}"><a href="{0}"><img src="{0}" alt="{1}" loading="lazy"></a><figcaption>{1}</figcaption></figure>)",
          urlPath(rel), escape(caption), anchor("c-", i["view"].str() + "-" + i["camera"].str()));
  }
  return s + "</div>\n</section>\n";
}

// ---- the page -----------------------------------------------------------------------------------

Ref lookup(const std::map<std::string, json>& files, const std::string& file, const std::string& pointer) {
  const auto it = files.find(file);
  if (it == files.end()) throw Error(fmt::format("report: no content given for {}", file));
  const json::json_pointer p(pointer);
  if (!it->second.contains(p)) throw Error(fmt::format("report: {} has nothing at '{}'", file, pointer));
  return {it->first, pointer, it->second.at(p)};
}

std::string summary(const Page& page, const std::vector<Ref>& scenarios, const std::vector<Column>& cols) {
  std::string s = "<section id=\"summary\"><h2>Summary</h2>\n";
  if (!scenarios.empty()) {
    std::vector<std::vector<std::string>> rows;
    for (std::size_t k = 0; k < scenarios.size(); ++k) {
      const Ref& r = scenarios[k];
      std::size_t false_removals = 0, unmet = 0;
      for (const auto& v : r["views"].items()) {
        false_removals += v->at("false_removals").size();
        unmet += v->at("failures").size();
      }
      const Ref views = r["views"];
      rows.push_back(
          {fmt::format(R"(<a href="#{}">{}</a>)", anchor("s-", r["name"].str()), text(r["name"])),
           verdictHtml((*r)["passed"].get<bool>()), num(views), std::to_string(unmet), std::to_string(false_removals),
           views->empty() ? "" : num(views[views->size() - 1]["ghost_faces"]), escape(page.scenarios[k].description)});
    }
    s += table({"scenario", "verdict", "views", "unmet expectations", "false removals", "ghost faces at the end",
                "what it shows"},
               rows);
  }
  if (!cols.empty()) {
    std::vector<std::vector<std::string>> rows;
    for (const auto& c : cols) {
      const Ref t = c.eval["total"];
      rows.push_back({"<a href=\"#evaluation\">" + escape(c.label) + "</a>", num(c.eval["seeds"]), num(t["residual"]),
                      num(t["ghost_faces"]), num(t["missing_faces"]), num(t["false_removals"]),
                      num(c.eval["failed_runs"])});
    }
    s += table({"evaluation", "seeds", "residual", "ghost faces", "missing faces", "false removals", "failed runs"},
               rows, "the evaluation, counted over all runs (paper: residual 1)");
  }
  return s + "</section>\n";
}

}  // namespace

namespace {

// The mesh of a world for the 3D view, each face's class and owner from `label`.
template <typename Label>
nlohmann::json meshOf(const brep::BRep& world, Label label) {
  const brep::TriangleMesh mesh = brep::triangulate(world);
  json positions = json::array(), triangles = json::array(), triangle_face = json::array(), faces = json::array();
  for (const auto& p : mesh.positions) {
    for (int k = 0; k < 3; ++k)
      positions.push_back(std::round(static_cast<double>(p[k]) * 1e4) / 1e4);  // 0.1 mm is plenty on screen
  }
  for (const auto i : mesh.indices) triangles.push_back(i);
  for (const auto f : mesh.triangle_face) triangle_face.push_back(f);
  for (const auto& f : world.faces()) {
    const auto [cls, owner] = label(f);
    faces.push_back({{"id", f.id}, {"class", cls}, {"owner", owner}});
  }
  return {{"positions", positions}, {"triangles", triangles}, {"triangle_face", triangle_face}, {"faces", faces}};
}

const char* classOf(brep::FaceId id, const std::set<brep::FaceId>& inserted, const std::set<brep::FaceId>& validated,
                    const std::set<brep::FaceId>& occluded, const std::set<brep::FaceId>& removed) {
  return inserted.contains(id)    ? "added"
         : validated.contains(id) ? "validated"
         : occluded.contains(id)  ? "occluded"
         : removed.contains(id)   ? "removed"
                                  : "not decided";
}

}  // namespace

nlohmann::json worldMesh(const sim::ScenarioResult& result) {
  std::set<brep::FaceId> inserted, validated, occluded, removed;
  if (!result.views.empty()) {
    const sim::ViewResult& last = result.views.back();
    inserted.insert(last.update.inserted.begin(), last.update.inserted.end());
    validated.insert(last.validated.begin(), last.validated.end());
    occluded.insert(last.occluded.begin(), last.occluded.end());
    removed.insert(last.removed.begin(), last.removed.end());
  }
  return meshOf(result.world, [&](const brep::Face& f) {
    std::string owner = "?";
    if (const auto it = result.world_origins.find(f.id); it != result.world_origins.end()) {
      const sim::FaceOwner& o = it->second;
      const bool present = std::any_of(result.present.begin(), result.present.end(), [&](const sim::PlacedObject& p) {
        return p.object == o.object && p.version == o.version;
      });
      owner = o.kind == sim::FaceOwner::Kind::kTable ? "table"
              : o.kind == sim::FaceOwner::Kind::kArm ? "arm"
              : present                              ? o.object
                                                     : fmt::format("{}#{} (gone)", o.object, o.version);
    }
    return std::pair<std::string, std::string>{classOf(f.id, inserted, validated, occluded, removed), owner};
  });
}

nlohmann::json worldMesh(const brep::BRep& world, const nlohmann::json& last_view) {
  const auto ids = [&](const char* key) {
    std::set<brep::FaceId> out;
    if (last_view.contains(key)) {
      for (const auto& id : last_view[key]) out.insert(id.get<brep::FaceId>());
    }
    return out;
  };
  const auto inserted = ids("inserted"), validated = ids("validated"), occluded = ids("occluded"),
             removed = ids("removed");
  return meshOf(world, [&](const brep::Face& f) {
    return std::pair<std::string, std::string>{classOf(f.id, inserted, validated, occluded, removed),
                                               f.working_surface ? "table" : "?"};
  });
}

std::filesystem::path write(const std::filesystem::path& dir, const Page& page,
                            const std::map<std::string, nlohmann::json>& files) {
  std::vector<Ref> scenarios;
  for (const auto& part : page.scenarios) scenarios.push_back(lookup(files, part.file, part.pointer));
  std::vector<Column> cols;
  for (const auto& part : page.evaluation) cols.push_back({part.label, lookup(files, part.file, part.pointer)});

  std::string body = "<h1>" + escape(page.title) + "</h1>\n";
  std::vector<std::vector<std::string>> facts;
  for (const auto& [k, v] : page.facts) facts.push_back({escape(k), escape(v)});
  body += table({"", ""}, facts);
  const bool has_summary = !scenarios.empty() || !cols.empty();
  body += has_summary ? "<nav><a href=\"#summary\">summary</a>" : "<nav>";
  if (!cols.empty()) body += "<a href=\"#evaluation\">evaluation</a>";
  if (page.track) body += "<a href=\"#sequence\">the sequence</a>";
  if (page.calibration) body += "<a href=\"#calibration\">the calibration</a>";
  for (const auto& r : scenarios)
    body += fmt::format(R"(<a href="#{}">{}</a>)", anchor("s-", r["name"].str()), text(r["name"]));
  body += "</nav>\n";
  if (has_summary) body += summary(page, scenarios, cols);
  if (!cols.empty()) body += evaluationSection(cols);
  if (page.track) body += trackSection(*page.track, lookup(files, page.track->file, ""), dir);
  if (page.calibration) body += calibrationSection(*page.calibration, lookup(files, page.calibration->file, ""), dir);
  for (std::size_t k = 0; k < scenarios.size(); ++k) body += scenarioSection(page.scenarios[k], scenarios[k], k, dir);
  std::string sources;
  for (const auto& [name, doc] : files) sources += fmt::format("{}{}", sources.empty() ? "" : ", ", escape(name));
  body += fmt::format(
      "<footer class=\"muted\"><p>facet {}. Every figure on this page is read from {} in this folder; the pictures are "
      "the PNGs "
      "beside it.</p></footer>\n",
      kVersion, sources);

  const std::string html = fmt::format(R"(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>{}</title>
<style>
{}</style></head>
<body>
{}<script>
{}</script>
</body></html>
)",
                                       escape(page.title), kReportCss, body, kReportJs);
  const std::filesystem::path path = dir / "report.html";
  facet::json::writeFileAtomic(path, html);
  return path;
}

}  // namespace facet::app::report
