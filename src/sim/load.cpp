// Loading what a run needs: the simulated sensor and the robot from a calib folder (loadRunParams),
// the object database, and the evaluation scenes (their files where present, else built in).
#include "facet/sim/run.hpp"

#include <facet/sim/objects.hpp>
#include <facet/sim/scenario.hpp>

#include <fmt/format.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/paths.hpp"
#include "facet/core/error.hpp"

namespace facet::sim {

std::filesystem::path defaultCalibDir() { return paths::findShipped("FACET_CALIB_DIR", "calib", "ensenso_n10.json"); }

std::filesystem::path simSensorPath(const std::filesystem::path& calib_dir, const std::string& sim_sensor) {
  const bool is_path =
      sim_sensor.find('/') != std::string::npos || std::filesystem::path(sim_sensor).extension() == ".json";
  return is_path ? std::filesystem::path(sim_sensor) : calib_dir / ("sim_" + sim_sensor + ".json");
}

RunParams loadRunParams(const std::filesystem::path& calib_dir, const std::string& sim_sensor) {
  RunParams p;
  const std::filesystem::path file = simSensorPath(calib_dir, sim_sensor);
  if (std::filesystem::exists(file)) {
    p.sensor = loadSimSensorConfig(file);
  } else if (sim_sensor != "n10") {  // the N10 falls back to its nominal values; a sensor asked for must be there
    throw Error(fmt::format("simulated sensor '{}': no file {}", sim_sensor, file.string()));
  }
  p.robot = loadRobotSetup(calib_dir);
  return p;
}

brep::ObjectDatabase loadDatabase(const std::filesystem::path& data_dir) {
  if (std::filesystem::exists(data_dir / "objects" / "index.json"))
    return brep::ObjectDatabase::load(data_dir / "objects");
  return builtinObjects();
}

std::vector<Scenario> evaluationScenes(const std::filesystem::path& data_dir, const brep::ObjectDatabase& database,
                                       int count) {
  std::vector<Scenario> out;
  for (int i = 0; i < count; ++i) {
    const auto path = data_dir / "scenarios" / fmt::format("eval_{}.json", i + 1);
    out.push_back(std::filesystem::exists(path) ? loadScenario(path)
                                                : evaluationScene(i % 5, database, static_cast<std::uint64_t>(i + 1)));
  }
  return out;
}

}  // namespace facet::sim
