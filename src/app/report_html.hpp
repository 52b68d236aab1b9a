#pragma once
// Internal to the CLI: report.html, the one page a person opens to judge a run, for facet demo, run,
// explore and eval alike. Every number on the page is read from the JSON files the command
// wrote beside it, and each such cell names its file and JSON pointer (data-json="result.json#/views/0/
// added"), so a test can hold the page against the files. Pictures are referenced relatively: the
// runs already write them as PNGs in the folder, and inlining them would multiply the page's size.
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "facet/sim/run.hpp"

namespace facet::app::report {

/// Text for HTML element content and quoted attribute values (& < > " ').
std::string escape(std::string_view text);

/// The final world of a run for the page's 3D view: brep::triangulate's triangles ({"positions": [x, y,
/// z, ...] in metres, world frame; "triangles": [i, j, k, ...]; "triangle_face": index into "faces"}),
/// and per face {"id", "class": the last view's set ("validated", "added" = inserted, "occluded",
/// "removed" = in R but kept, "not decided"), "owner": the bookkeeping's ("table", "b", "b#0 (gone)",
/// "arm", "?" for no single owner)}.
nlohmann::json worldMesh(const sim::ScenarioResult& result);

/// The world of a tracked sequence (facet track) for the 3D view: the same mesh, each face's class from
/// the last view's record ("inserted", "validated", "occluded", "removed"), owner "?" (no ground truth).
nlohmann::json worldMesh(const brep::BRep& world, const nlohmann::json& last_view);

/// A tracked sequence's section (facet track): its views from result.json, with each view's colour
/// image and overlay (views/<label>.color.png, views/<label>.overlay.png) in its strip.
struct TrackPart {
  std::string file;   ///< "result.json"
  std::string views;  ///< the key of the views array in it: "views"
  nlohmann::json world_mesh;
};

/// One scenario's section: its record (ScenarioResult::toJson) inside one of the folder's files.
struct ScenarioPart {
  std::string file;                ///< the JSON file, by name in the report's folder ("result.json")
  std::string pointer;             ///< where the record sits in it: "" (the whole file) or "/scenarios/0"
  std::string description;         ///< the scenario's free text; may be empty
  std::filesystem::path pictures;  ///< folder of the views' PNGs, relative to the report's folder; empty: none written
  std::string no_pictures_hint;    ///< said in place of the pictures when there are none ("run with --png")
  nlohmann::json world_mesh;       ///< worldMesh of the run
};

/// One column of the evaluation tables: an EvaluationResult::toJson inside one of the folder's files.
struct EvaluationPart {
  std::string label;    ///< the column's heading ("fixed", "planned", "recognizer oracle")
  std::string file;     ///< "eval.json", "report.json"
  std::string pointer;  ///< "" or "/evaluation"
};

/// A hand-eye calibration from images (facet calibrate --images): the images' records in one of the
/// folder's files, each image drawn with its detection as images/<view>.<camera>.png.
struct CalibrationPart {
  std::string file;    ///< "result.json"
  std::string images;  ///< the key of the images array in it: "images"
};

struct Page {
  std::string title;                                       ///< "facet demo"
  std::vector<std::pair<std::string, std::string>> facts;  ///< at the top: ("device", "llvmpipe"), ...
  std::vector<ScenarioPart> scenarios;
  std::vector<EvaluationPart> evaluation;      ///< empty: no evaluation section
  std::optional<TrackPart> track;              ///< a tracked sequence (facet track)
  std::optional<CalibrationPart> calibration;  ///< a calibration from images
};

/// Writes dir/report.html and returns its path. `files` maps each file the page reads (by name in
/// dir) to its content as written there. Throws facet::Error naming the file and pointer of a value
/// the page needs and does not find, or the report when it cannot be written.
std::filesystem::path write(const std::filesystem::path& dir, const Page& page,
                            const std::map<std::string, nlohmann::json>& files);

}  // namespace facet::app::report
