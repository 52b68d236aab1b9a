// The object database: model B-Reps by name, in insertion order, read from and written to a folder.
#include "facet/brep/database.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <utility>

#include "core/json_util.hpp"
#include "facet/brep/io.hpp"
#include "core/file_error.hpp"
#include "facet/core/error.hpp"

namespace facet::brep {
namespace {

constexpr const char* kIndexFile = "index.json";

// The folder format save writes: index.json lists the models, one B-Rep file per model.
ObjectDatabase loadIndexed(const std::filesystem::path& folder) {
  const auto index_path = folder / kIndexFile;
  const nlohmann::json index = json::readFile(index_path);
  const auto& list = json::field(index, "objects", index_path.string());
  if (!list.is_array()) throw Error(fmt::format("{}: 'objects' must be an array", index_path.string()));
  ObjectDatabase db;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string ctx = fmt::format("{}: objects[{}]", index_path.string(), i);
    std::string name, description;
    bool curved = false;
    try {
      name = json::field(list[i], "name", ctx).get<std::string>();
      description = list[i].value("description", "");
      curved = list[i].value("curved", false);
    } catch (const nlohmann::json::exception& e) {  // a field of the wrong type
      throw Error(fmt::format("{}: {}", ctx, e.what()));
    }
    const auto path = folder / (name + ".json");
    BRep model = load(path);
    const auto violations = model.validate();
    if (!violations.empty())
      throw Error(fmt::format("{}: invalid B-Rep: {}", path.string(), violations.front().message));
    if (db.find(name) != nullptr) throw Error(fmt::format("{}: model '{}' is listed twice", ctx, name));
    db.add(ObjectModel::fromBRep(std::move(name), std::move(model), std::move(description), curved));
  }
  return db;
}

// A folder of plain B-Rep files: every *.json, sorted by file name, named by its stem.
ObjectDatabase loadPlainFiles(const std::filesystem::path& folder) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    if (entry.path().extension() == ".json") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  ObjectDatabase db;
  for (const auto& path : files) db.add(ObjectModel::fromBRep(path.stem().string(), load(path)));
  return db;
}

}  // namespace

ObjectModel ObjectModel::fromBRep(std::string name, BRep brep, std::string description, bool curved) {
  ObjectModel m;
  m.name = std::move(name);
  m.description = std::move(description);
  m.brep = std::move(brep);
  m.curved = curved;
  for (const auto& v : m.brep.vertices()) {
    m.radius_m = std::max(m.radius_m, v.position.head<2>().norm());
    m.height_m = std::max(m.height_m, v.position.z());
  }
  return m;
}

ObjectDatabase ObjectDatabase::load(const std::filesystem::path& folder) {
  if (!std::filesystem::is_directory(folder)) {
    throw Error(fmt::format("object database: {} is not a folder", folder.string()), ErrorCode::kInvalidFile);
  }
  // The messages name the file; a value its checks refused makes it a file that cannot be read.
  return core::asFileError(
      [&] { return std::filesystem::exists(folder / kIndexFile) ? loadIndexed(folder) : loadPlainFiles(folder); });
}

void ObjectDatabase::save(const std::filesystem::path& folder) const {
  std::filesystem::create_directories(folder);
  nlohmann::json index;
  index["format"] = "facet.objects/1";
  index["comment"] =
      "Object database of the simulation (facet::sim::builtinObjects). One B-Rep file per object, "
      "named by the object; object frame: resting on z = 0, metres.";
  index["objects"] = nlohmann::json::array();
  for (const auto& m : models_) {
    brep::save(m.brep, folder / (m.name + ".json"));
    nlohmann::json entry = {{"name", m.name},
                            {"description", m.description},
                            {"faces", m.brep.faces().size()},
                            {"radius_m", m.radius_m},
                            {"height_m", m.height_m}};
    if (m.curved) entry["curved"] = true;  // only where set: the polyhedral objects' entries stay as they were
    index["objects"].push_back(entry);
  }
  json::writeFileAtomic(folder / kIndexFile, index.dump(2) + "\n");
}

void ObjectDatabase::add(ObjectModel model) {
  if (model.name.empty()) throw Error("object database: a model needs a name");
  if (by_name_.contains(model.name))
    throw Error(fmt::format("object database: model '{}' is there already", model.name));
  by_name_.emplace(model.name, models_.size());
  models_.push_back(std::move(model));
}

const ObjectModel* ObjectDatabase::find(const std::string& name) const {
  const auto it = by_name_.find(name);
  return it == by_name_.end() ? nullptr : &models_[it->second];
}

const ObjectModel& ObjectDatabase::at(const std::string& name) const {
  const ObjectModel* m = find(name);
  if (m == nullptr) throw Error(fmt::format("unknown object model '{}' (not in the object database)", name));
  return *m;
}

std::vector<std::string> ObjectDatabase::names() const {
  std::vector<std::string> out;
  for (const auto& m : models_) out.push_back(m.name);
  return out;
}

}  // namespace facet::brep
