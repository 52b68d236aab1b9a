// report.html's evaluation section (report_parts.hpp): the paper's table beside ours, per scene and
// per seed, the stage times and the notes, and the SVG bar charts they are plotted in.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "app/report_parts.hpp"
#include "facet/sim/run.hpp"

namespace facet::app::report {
namespace {

// ---- SVG plots ------------------------------------------------------------------------------

struct Series {
  std::string name, colour;
  std::vector<double> values;  // one per category
};

// A step of 1, 2 or 5 times a power of ten near `x`, for an axis's ticks.
double niceStep(double x) {
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (const double m : {1.0, 2.0, 5.0}) {
    if (m * p >= x) return m * p;
  }
  return 10.0 * p;
}

// Grouped bars, one group per category, one bar per series; readable without JavaScript (the values
// are in each bar's <title> too).
std::string barChart(std::string_view title, std::string_view unit, const std::vector<std::string>& categories,
                     const std::vector<Series>& series) {
  if (categories.empty() || series.empty()) return "<p class=\"muted\">" + escape(title) + ": nothing to plot.</p>\n";
  constexpr double kW = 760, kH = 264, kLeft = 52, kRight = 12, kTop = 44, kBottom = 70;
  double max = 0;
  for (const auto& s : series) {
    for (double v : s.values) max = std::max(max, v);
  }
  const double step = niceStep(std::max(max, 1.0) / 4);  // an all-zero plot still gets an axis to 1
  const double top_value = std::max(step, std::ceil(max / step) * step);
  const double plot_h = kH - kTop - kBottom, plot_w = kW - kLeft - kRight;
  const auto y = [&](double v) { return kTop + plot_h * (1 - v / top_value); };
  std::string s = fmt::format(
      R"(<svg xmlns="http://www.w3.org/2000/svg" width="{0}" height="{1}" viewBox="0 0 {0} {1}" role="img">)", kW, kH);
  s += fmt::format(R"(<title>{}</title><text x="{}" y="16" font-weight="600">{} ({})</text>)", escape(title), kLeft,
                   escape(title), escape(unit));
  for (double v = 0; v <= top_value + 1e-9 * top_value; v += step) {
    s += fmt::format(
        R"(<line x1="{0}" x2="{1}" y1="{2:.1f}" y2="{2:.1f}" stroke="#ddd"/><text x="{3}" y="{4:.1f}" text-anchor="end">{5:g}</text>)",
        kLeft, kW - kRight, y(v), kLeft - 4, y(v) + 4, v);
  }
  const double group = plot_w / static_cast<double>(categories.size());
  const double bar = group * 0.8 / static_cast<double>(series.size());
  const bool slanted = categories.size() > 8;
  for (std::size_t c = 0; c < categories.size(); ++c) {
    const double x0 = kLeft + group * static_cast<double>(c) + group * 0.1;
    for (std::size_t k = 0; k < series.size(); ++k) {
      const double v = c < series[k].values.size() ? series[k].values[c] : 0.0;
      s += fmt::format(
          R"(<rect x="{:.1f}" y="{:.1f}" width="{:.1f}" height="{:.1f}" fill="{}"><title>{} {}: {:g} {}</title></rect>)",
          x0 + bar * static_cast<double>(k), y(v), std::max(bar - 1, 1.0), kTop + plot_h - y(v), series[k].colour,
          escape(categories[c]), escape(series[k].name), v, escape(unit));
    }
    const double xc = x0 + group * 0.4, yl = kTop + plot_h + 14;
    s +=
        slanted
            ? fmt::format(
                  R"svg(<text x="{0:.1f}" y="{1:.1f}" text-anchor="end" transform="rotate(-35 {0:.1f} {1:.1f})">{2}</text>)svg",
                  xc, yl, escape(categories[c]))
            : fmt::format(R"(<text x="{:.1f}" y="{:.1f}" text-anchor="middle">{}</text>)", xc, yl,
                          escape(categories[c]));
  }
  s += fmt::format(R"(<line x1="{0}" x2="{0}" y1="{1}" y2="{2}" stroke="#444"/>)", kLeft, kTop, kTop + plot_h);
  double lx = kLeft;
  for (const auto& ser : series) {
    s += fmt::format(R"(<rect x="{:.1f}" y="23" width="10" height="10" fill="{}"/><text x="{:.1f}" y="32">{}</text>)",
                     lx, ser.colour, lx + 14, escape(ser.name));
    lx += 120;
  }
  return s + "</svg>\n";
}

// ---- the evaluation -----------------------------------------------------------------------------

// The paper's rows (section 4.2, as sim::paperTable prints them) beside one column per protocol or
// recogniser: the mean per seed, and for single figures the count over all runs.
std::string paperTable(const std::vector<Column>& cols) {
  std::vector<std::string> head{"mean per seed (count in all runs)", "paper"};
  for (const auto& c : cols) head.push_back(c.label);
  std::vector<std::vector<std::string>> rows;
  for (const sim::PaperRow& row : sim::paperRows()) {
    std::vector<std::string> cells{escape(row.label), escape(row.paper)};
    for (const auto& c : cols) {
      const Ref mean = c.eval["mean_per_seed"];
      cells.push_back(row.key_static ? num(mean[row.key]) + " / " + num(mean[row.key_static])
                                     : num(mean[row.key]) + " (" + num(c.eval["total"][row.key]) + ")");
    }
    rows.push_back(cells);
  }
  const auto add = [&](const char* label, auto cell) {
    std::vector<std::string> cells{escape(label), ""};
    for (const auto& c : cols) cells.push_back(cell(c.eval));
    rows.push_back(cells);
  };
  add("faces with no single owner (bookkeeping)", [](const Ref& e) {
    return num(e["mean_per_seed"]["unexplained_faces"]) + " (" + num(e["total"]["unexplained_faces"]) + ")";
  });
  add("seeds; failed runs", [](const Ref& e) { return num(e["seeds"]) + "; " + num(e["failed_runs"]); });
  add("views per dynamic run: median (all runs)",
      [](const Ref& e) { return num(e["views"]["used"]["median"]) + " (" + num(e["views"]["used"]["sum"], 0) + ")"; });
  add("views until every object is recognised: median (runs that never get there; of them, without the curved "
      "objects)",
      [](const Ref& e) {
        const Ref u = e["views"]["until_recognised"];
        const std::string polyhedral = u.has("never_without_curved") ? "; " + num(u["never_without_curved"]) : "";
        return ((*u)["runs"].get<std::size_t>() ? num(u["median"]) : std::string("—")) + " (" + num(u["never"]) +
               polyhedral + ")";
      });
  add("planning per planned view, ms: median / p95", [](const Ref& e) {
    if (!e["timings_ms"].has("plan")) return std::string("—");
    return num(e["timings_ms"]["plan"]["median"]) + " / " + num(e["timings_ms"]["plan"]["p95"]);
  });
  add("recognition: precision / recall",
      [](const Ref& e) { return num(e["recognition"]["precision"], 2) + " / " + num(e["recognition"]["recall"], 2); });
  add("pose error of right hypotheses: mm / deg", [](const Ref& e) {
    return num(e["recognition"]["mean_translation_error_mm"], 2) + " / " +
           num(e["recognition"]["mean_rotation_error_deg"], 2);
  });
  return table(head, rows, "the paper's table beside ours");
}

std::string perSceneTable(const Column& c) {
  std::vector<std::vector<std::string>> rows;
  const Ref scenes = c.eval["scenes"];
  for (const auto& name : scenes.keys()) {
    const Ref x = scenes[name];
    rows.push_back({escape(name), num(x["dynamic_faces"]), num(x["static_faces"]), num(x["residual"]),
                    num(x["ghost_faces"]), num(x["missing_faces"]), num(x["false_removals"]),
                    num(x["unexplained_faces"]), num(x["recognition"]["precision"], 2),
                    num(x["recognition"]["recall"], 2)});
  }
  return table({"scene", "dynamic faces", "static faces", "residual", "ghost", "missing", "false removals",
                "no single owner", "precision", "recall"},
               rows, c.label + ": per scene, summed over the seeds");
}

// Per scene and seed: the table, and the plot of what should be zero.
std::string perSeedHtml(const Column& c) {
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> categories;
  std::vector<Series> series{{"residual", "#d95f02", {}},
                             {"ghost", "#7570b3", {}},
                             {"missing", "#1b9e77", {}},
                             {"false removals", "#e7298a", {}}};
  const Ref scenes = c.eval["scenes"];
  for (const auto& name : scenes.keys()) {
    for (const auto& x : scenes[name]["per_seed"].items()) {
      rows.push_back({escape(name), num(x["seed"]), num(x["views"]), num(x["views_until_recognised"]),
                      num(x["dynamic_faces"]), num(x["static_faces"]), num(x["residual"]), num(x["ghost_faces"]),
                      num(x["missing_faces"]), num(x["false_removals"]), num(x["seconds"]),
                      x.has("error") ? "<span class=\"fail\">" + text(x["error"]) + "</span>" : ""});
      categories.push_back(fmt::format("{} s{}", name, x->at("seed").dump()));
      const char* keys[] = {"residual", "ghost_faces", "missing_faces", "false_removals"};
      for (std::size_t k = 0; k < series.size(); ++k) series[k].values.push_back(x->at(keys[k]).get<double>());
    }
  }
  return table({"scene", "seed", "views", "recognised after", "dynamic faces", "static faces", "residual", "ghost",
                "missing", "false removals", "seconds", "error"},
               rows, c.label + ": per scene and seed") +
         barChart(c.label + ": residual, ghost, missing faces and false removals per run", "faces", categories, series);
}

std::string stageChart(const Column& c) {
  std::vector<std::string> stages;
  std::vector<Series> series{{"median", "#4c78a8", {}}, {"p95", "#f58518", {}}};
  const Ref t = c.eval["timings_ms"];
  for (const auto& stage : ordered(t, kStages)) {
    stages.push_back(stage);
    series[0].values.push_back(t[stage]->at("median").get<double>());
    series[1].values.push_back(t[stage]->at("p95").get<double>());
  }
  return barChart(c.label + ": stage times per view (both runs)", "ms", stages, series);
}

// The notes name each residual, ghost, missing face and false removal; grouped by what they say.
std::string notesHtml(const Column& c) {
  static const std::pair<const char*, const char*> kKinds[] = {{": residual ", "residual"},
                                                               {": ghost ", "ghost"},
                                                               {": missing face ", "missing"},
                                                               {": false removal ", "false removal"},
                                                               {": unattributed ", "no single owner"},
                                                               {"run failed", "failed run"}};
  std::vector<std::vector<std::string>> rows;
  const Ref notes = c.eval["notes"];
  for (const auto& n : notes.items()) {
    const std::string line = n.str();
    std::string kind = "other";
    for (const auto& [needle, name] : kKinds) {
      if (line.find(needle) != std::string::npos) {
        kind = name;
        break;
      }
    }
    rows.push_back({escape(kind), text(n)});
  }
  if (rows.empty()) return "<p>" + escape(c.label) + ": no residual, ghost or missing face, no false removal.</p>\n";
  return table({"kind", "which and why"}, rows,
               c.label + ": the faces behind the figures (" + std::to_string(rows.size()) + " notes)");
}

}  // namespace

std::string evaluationSection(const std::vector<Column>& cols) {
  std::string s =
      "<section id=\"evaluation\"><h2>Evaluation: the dynamic run against a static run of the final scene</h2>\n";
  s += "<p>Per scene and seed, the scene is run with its changes (dynamic) and once more without them, on the final "
       "scene (static); the two world models are compared face by face (η). Ghost, missing faces and false removals "
       "come from the simulation's bookkeeping. The evaluation runs write no pictures; each residual, ghost or "
       "missing face is named below.</p>\n";
  s += paperTable(cols);
  for (const auto& c : cols) {
    s += "<h3>" + escape(c.label) + "</h3>\n";
    s += perSceneTable(c) + perSeedHtml(c) + stageChart(c) + notesHtml(c);
  }
  return s + "</section>\n";
}

}  // namespace facet::app::report
