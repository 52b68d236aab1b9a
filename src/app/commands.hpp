#pragma once
// Subcommands of the `facet` tool. Each add*Command registers one subcommand and its handler;
// handlers throw facet::Error on bad input, and main() turns that into a message and exit code 1.
#include <CLI/CLI.hpp>

#include <string>

#include "facet/recon/cloud.hpp"
#include "facet/registration/registration.hpp"
#include "facet/sensor/camera.hpp"

namespace facet::app {

void addBrepCommand(CLI::App& app);
void addDemoCommand(CLI::App& app);
void addCalibrateCommand(CLI::App& app);
void addReconstructCommand(CLI::App& app);
void addRenderCommand(CLI::App& app);
void addClassifyCommand(CLI::App& app);
void addRunCommand(CLI::App& app);      // sim
void addEvalCommand(CLI::App& app);     // sim
void addExploreCommand(CLI::App& app);  // sim
void addUpdateCommand(CLI::App& app);
void addTrackCommand(CLI::App& app);
void addRecognizeCommand(CLI::App& app);

/// K from a text file (three lines of three numbers) and the image size "WxH"; throws facet::Error
/// naming the file or the size.
sensor::PinholeCamera readIntrinsics(const std::string& path, const std::string& size);

/// The sensor a command projects with: the sensor file (camera + limits), with the camera replaced by
/// `intrinsics` (K, as readIntrinsics reads it, and `size`) where given; without a sensor file the
/// N10's nominal limits. Throws facet::Error naming `who` for --intrinsics without --size.
sensor::SensorConfig sensorFromOptions(const std::string& sensor_file, const std::string& intrinsics,
                                       const std::string& size, const char* who);

/// One view's measurement as `facet reconstruct` and `facet classify` take it: an organized cloud
/// (PCD, camera frame) or a 16-bit depth PNG with its intrinsics file (K, as `recon::loadIntrinsics`
/// reads it) and metres per unit. Exactly one of `cloud` and `depth`; throws facet::Error saying
/// which option is missing, naming `who` (the command).
recon::OrganizedCloud loadViewCloud(const std::string& cloud, const std::string& depth, const std::string& intrinsics,
                                    double depth_scale_m, const char* who);

/// View-to-world registration as the commands that integrate or classify a view take it:
/// `--registration on|off` and `--registration-params FILE` (registration::RegistrationParams as JSON).
struct RegistrationOptions {
  std::string mode = "on";
  std::string params_file;
  /// The parameters they name; throws facet::Error naming the file or the mode.
  registration::RegistrationParams params() const;
};
void addRegistrationOptions(CLI::App* cmd, RegistrationOptions& options);
/// The simulation's pose options (run, explore, eval): `--pose-error none|robot` (what facet is told
/// the camera pose is) and `--registration on|off` (the tracker's registration).
void addSimPoseOptions(CLI::App* cmd, std::string& pose_error, std::string& registration);

}  // namespace facet::app
