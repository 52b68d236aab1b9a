#pragma once
// Internal to the CLI: one-line summaries of simulated views and scenarios (facet run / demo).
#include <fmt/format.h>

#include <map>
#include <string>

#include "facet/sim/run.hpp"

namespace facet::app {

/// "A 9 (b 6, table 3)": a set's size and who its faces belong to.
inline std::string describeSet(const char* name, const std::vector<brep::FaceId>& set,
                               const std::map<brep::FaceId, std::string>& owners) {
  std::map<std::string, int> by;
  for (auto id : set) {
    auto it = owners.find(id);
    ++by[it == owners.end() ? "?" : it->second];
  }
  std::string s = fmt::format("{} {}", name, set.size());
  if (!by.empty()) {
    s += " (";
    bool first = true;
    for (const auto& [owner, n] : by) {
      s += fmt::format("{}{} {}", first ? "" : ", ", owner, n);
      first = false;
    }
    s += ")";
  }
  return s;
}

inline std::string describeView(const sim::ViewResult& v) {
  std::string false_removals;
  for (const auto& f : v.false_removals) false_removals += fmt::format(" {}({})", f.face, f.owner);
  return fmt::format(
      "view {} ({}): {} points, C {} faces; {}; {}; {}; {}; deleted {} (false removals {}{}), world {} -> {} "
      "faces; {:.0f} ms",
      v.view, v.label, v.cloud_points, v.current_faces, describeSet("A", v.added, v.owners_current),
      describeSet("V", v.validated, v.owners_world), describeSet("R", v.removed, v.owners_world),
      describeSet("O", v.occluded, v.owners_world), v.deleted, v.false_removals.size(),
      false_removals.empty() ? "" : ":" + false_removals, v.world_faces_before, v.world_faces_after,
      v.timings.pipeline_ms);
}

/// "hypotheses after: precision ...; 3 box_flat: right, 1.2 mm 0.4 deg (o2); ...".
inline std::string describeRecognitions(const sim::ViewResult& v) {
  std::string s = fmt::format("hypotheses after: {}", sim::describeRecognition(v.recognition));
  for (const auto& line : v.recognitions) s += "; " + line;
  return s;
}

inline std::string verdict(const sim::ScenarioResult& r) {
  std::size_t failures = 0;
  for (const auto& v : r.views) failures += v.failures.size();
  std::string s = fmt::format("{} {:<22}", r.passed() ? "PASS" : "FAIL", r.name);
  if (r.passed()) {
    s += fmt::format(" all expectations met over {} views; ghost faces at the end: {}", r.views.size(),
                     r.views.empty() ? 0 : r.views.back().ghost_faces);
  } else {
    s += fmt::format(" {} expectation(s) not met:", failures);
    for (const auto& v : r.views) {
      for (const auto& f : v.failures) s += fmt::format(" [view {}] {};", v.view, f);
    }
  }
  return s;
}

}  // namespace facet::app
