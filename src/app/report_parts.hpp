#pragma once
// Internal to report.html (report_html.hpp): what the page's sections share across its files. A value
// of the folder's JSON files with where it sits (Ref), the cells and tables made of such values, and the
// evaluation's section (report_evaluation.cpp); report_html.cpp defines the rest and writes the page.
#include <filesystem>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "app/report_html.hpp"
#include "facet/core/error.hpp"

namespace facet::app::report {

// A key as RFC 6901 writes it in a pointer ("~" and "/" escaped).
std::string pointerToken(std::string_view key);

// A value of one of the folder's files and where it sits there, so that a cell can name its source.
class Ref {
 public:
  Ref(const std::string& file, std::string pointer, const nlohmann::json& value)
      : file_(&file), pointer_(std::move(pointer)), value_(&value) {}

  Ref operator[](const std::string& key) const {
    if (!has(key)) throw Error(fmt::format("report: {} has no '{}'", source(), key));
    return {*file_, pointer_ + "/" + pointerToken(key), value_->at(key)};
  }
  Ref operator[](std::size_t i) const {
    if (!value_->is_array() || i >= value_->size())
      throw Error(fmt::format("report: {} has no element {}", source(), i));
    return {*file_, fmt::format("{}/{}", pointer_, i), value_->at(i)};
  }
  bool has(const std::string& key) const { return value_->is_object() && value_->contains(key); }
  const nlohmann::json& operator*() const { return *value_; }
  const nlohmann::json* operator->() const { return value_; }
  std::string source() const { return *file_ + "#" + pointer_; }
  std::vector<Ref> items() const {
    std::vector<Ref> out;
    for (std::size_t i = 0; i < value_->size() && value_->is_array(); ++i) out.push_back((*this)[i]);
    return out;
  }
  std::vector<std::string> keys() const {
    std::vector<std::string> out;
    if (value_->is_object()) {
      for (auto it = value_->begin(); it != value_->end(); ++it) out.push_back(it.key());
    }
    return out;
  }
  std::string str() const { return value_->is_string() ? value_->get<std::string>() : value_->dump(); }

 private:
  const std::string* file_;
  std::string pointer_;
  const nlohmann::json* value_;
};

// The object's keys in the order given first (a pipeline's stages, the planner's terms), then any others:
// the files hold them sorted by name.
std::vector<std::string> ordered(const Ref& r, std::initializer_list<const char*> first);
constexpr std::initializer_list<const char*> kStages = {"capture", "reconstruct", "project",  "classify",
                                                        "update",  "recognize",   "pipeline", "plan"};

// A number as the file holds it (integers whole, others to `decimals`; an array or object: its size;
// null: "never"), tagged with where it comes from.
std::string num(const Ref& r, int decimals = 1);
std::string text(const Ref& r);
std::string verdictHtml(bool passed);
// A table; the cells are HTML already (num, text, escape), the headings plain text.
std::string table(const std::vector<std::string>& head, const std::vector<std::vector<std::string>>& rows,
                  std::string_view caption = {});
// Percent-encodes a relative path for an href or src, segment by segment.
std::string urlPath(const std::filesystem::path& path);
// Anchors: letters, digits and '-' only, so they need no escaping anywhere.
std::string anchor(std::string_view prefix, std::string_view name);

// One column of the evaluation's tables: its heading and its EvaluationResult::toJson.
struct Column {
  std::string label;
  Ref eval;
};

// The evaluation's section: the paper's table beside the columns, then per column the scenes, the
// seeds (with a plot), the stage times and the notes.
std::string evaluationSection(const std::vector<Column>& cols);

}  // namespace facet::app::report
