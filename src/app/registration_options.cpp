// --registration on|off and --registration-params FILE, shared by the commands that take a view.
#include <fmt/format.h>

#include "app/commands.hpp"
#include "facet/core/error.hpp"
#include "facet/registration/params_json.hpp"

namespace facet::app {

registration::RegistrationParams RegistrationOptions::params() const {
  registration::RegistrationParams p;
  if (!params_file.empty()) p = registration::loadParams(params_file);
  if (mode != "on" && mode != "off") throw Error(fmt::format("--registration must be on or off, not '{}'", mode));
  p.enabled = p.enabled && mode == "on";
  return p;
}

void addRegistrationOptions(CLI::App* cmd, RegistrationOptions& options) {
  cmd->add_option("--registration", options.mode,
                  "view-to-world registration before classification: on (refines the pose, refuses a view beyond "
                  "the bound) or off (the pose as given, as the paper)")
      ->check(CLI::IsMember({"on", "off"}))
      ->capture_default_str();
  cmd->add_option("--registration-params", options.params_file, "registration parameters JSON (bound, prior, gates)");
}

void addSimPoseOptions(CLI::App* cmd, std::string& pose_error, std::string& registration) {
  cmd->add_option("--pose-error", pose_error,
                  "camera pose facet is given: none (the true one) or robot (what the arm reports: "
                  "perturbed DH table, encoder noise, a calibrated hand-eye X; the sensor still "
                  "captures at the true pose); a scenario's \"pose_error\" overrides it")
      ->capture_default_str()
      ->check(CLI::IsMember({"none", "robot"}));
  cmd->add_option("--registration", registration, "view-to-world registration in the tracker: on or off")
      ->capture_default_str()
      ->check(CLI::IsMember({"on", "off"}));
}

}  // namespace facet::app
