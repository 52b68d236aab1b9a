#pragma once
/// @file
/// The part of facet a robot controller calls. Build a SceneTracker once; for every view, hand it
/// the view's B-Rep (world frame) and camera pose, and read what changed:
///
///     facet::SceneTracker tracker(facet::TrackerConfig::fromFile("calib/tracker.json"));
///     facet::ViewReport r = tracker.integrate(current_brep, T_world_cam, hypotheses);
///     const facet::brep::BRep& world = tracker.world();
///
/// An update is transactional: if any step throws, world() is exactly as before and the
/// facet::Error says which step failed. After every update world() passes validate().

#include <facet/brep/brep.hpp>
#include <facet/change/change.hpp>
#include <facet/gpu/projector.hpp>
#include <facet/recog/recognizer.hpp>
#include <facet/recon/reconstruct.hpp>
#include <facet/registration/registration.hpp>
#include <facet/sensor/camera.hpp>
#include <facet/update/update.hpp>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

namespace facet {

struct TrackerConfig {
  sensor::SensorConfig sensor = sensor::nominalEnsensoN10();
  change::ChangeParams change;
  update::UpdateParams update;
  /// The working surface (table top) in the world frame; seeds the world model when given.
  std::optional<brep::FaceInput> working_surface;
  /// The projector (gpu::makeProjector): Vulkan by default; `projector.backend = gpu::Backend::kCpu`
  /// needs no GPU stack. When no Vulkan device can be opened, `projector.cpu_fallback` false (default)
  /// makes the constructor throw facet::Error saying why; true falls back to the CPU reference (same
  /// results, slower; projectorName() tells).
  gpu::ProjectorOptions projector;
  /// For integrate(cloud, ...): the reconstruction. The table is taken from working_surface.
  recon::ReconstructParams reconstruction;
  /// The recogniser stage (recog::Recognizer over the tracker's object database): after each update it
  /// looks at the new world (and the view's projection φ(C)) and keeps its hypotheses from view to
  /// view; the next update deletes by them (D_H0, D_H1) when integrate is given no hypotheses of its
  /// own. Off by default; turning it on needs a non-empty database.
  bool recognize = false;
  recog::RecognizerParams recognizer;
  /// View-to-world registration before classification (registration::registerView): on by default
  /// (the paper integrates at the reported pose; `registration.enabled = false` does that). A view
  /// it refuses makes integrate throw facet::Error (ErrorCode::kRefused), the world untouched.
  registration::RegistrationParams registration;

  /// Reads {"sensor": "ensenso_n10.json", "change": {...}, "update": {...}, "reconstruction": {...},
  /// "registration": {...}, "recognizer": {...}, "working_surface": {"size_m": [x, y], "T_world_table":
  /// 4x4}, "cpu_projector": bool, "cpu_fallback": bool, "recognize": bool, "comment": free text,
  /// ignored}, every member optional; the sensor file's path is relative to this file, and each
  /// module's part is the document of that module's paramsToJson (facet/<module>/params_json.hpp).
  /// Throws facet::Error (kInvalidFile) naming the file and the field on an unknown key, a missing or
  /// mistyped field, a count out of range, a negative distance or time, a fraction outside [0, 1], or
  /// a working surface that does not build.
  static TrackerConfig fromFile(const std::filesystem::path& path);
  /// The same document, already parsed (e.g. a Python dict): the sensor file's path is relative to
  /// `base_dir`, and `context` begins every error's message. Throws facet::Error (kInvalidArgument,
  /// or kInvalidFile for a sensor file that cannot be read) naming the field.
  static TrackerConfig fromJson(const nlohmann::json& document, const std::filesystem::path& base_dir = ".",
                                const std::string& context = "tracker configuration");

  /// The defaults for a recorded sequence (`facet track` without --config): a view the registration
  /// refuses cannot be taken again, and a robot's recorded poses are often off by centimetres and
  /// degrees (the APC shelf robot's by up to 36 mm / 3.7°). So the registration may correct up to
  /// 80 mm / 8° from a prior of 30 mm / 3°, keeps a correction only where the view's measured depth
  /// agrees better with it (registration.verify_depth), and δ(z) is widened by 4σ of what the pose's
  /// fit leaves uncertain (change.phi.pose_sigma_k). Everything else as TrackerConfig{} (which keeps
  /// the library's 20 mm / 2° bound for a controller that can move the arm and look again).
  static TrackerConfig forRecordedSequence();
};

struct StageTimings {
  double reconstruct_ms = 0;  ///< integrate(cloud, ...) only
  double register_ms = 0;     ///< view-to-world registration, when on
  double project_ms = 0;
  double classify_ms = 0;
  double update_ms = 0;
  double recognize_ms = 0;  ///< the recogniser stage, when on
  double total_ms = 0;
  /// {"reconstruct", "register", "project", "classify", "update", "recognize", "total"}, milliseconds.
  nlohmann::json toJson() const;
};

struct ViewReport {
  std::uint32_t view = 0;
  change::ChangeSet changes;
  /// The registration (used false when off): the correction applied to the reported pose, its 1σ.
  registration::RegistrationResult registration;
  update::UpdateReport update;  ///< what the update did (the new world is the tracker's world())
  StageTimings timings;
  std::size_t world_faces = 0;
  /// integrate(cloud, ...): the view's B-Rep faces, and the share of the cloud's measured pixels that
  /// lie on one of them (recon::ReconstructResult::coverage); -1 for the other integrate calls.
  std::size_t current_faces = 0;
  double coverage = -1.0;
  /// With registration.verify_depth and the view's cloud: the measured pixels that agree with the
  /// world's depth at the corrected and at the reported pose, and whether the correction was dropped
  /// for agreeing less (then the view was integrated at the reported pose).
  std::uint32_t depth_agree_corrected = 0, depth_agree_reported = 0;
  bool correction_dropped = false;
  /// With the view's cloud: the robust spread (1.4826 · median absolute deviation) of measured depth
  /// minus φ(W)'s depth at the integrated pose, over the pixels where they lie within 0.1 m: how well
  /// the world and the view agree in depth (sensor noise, pose and calibration error together); -1
  /// without a cloud or with fewer than 100 such pixels.
  double depth_spread_m = -1.0;
  /// The recogniser stage's hypotheses after this view (empty when the stage is off).
  std::vector<recog::Recognition> recognitions;
  nlohmann::json toJson() const;
};

class SceneTracker {
 public:
  explicit SceneTracker(TrackerConfig config, brep::ObjectDatabase database = {});
  ~SceneTracker();
  SceneTracker(SceneTracker&&) noexcept;
  SceneTracker& operator=(SceneTracker&&) noexcept;

  /// Integrates one view. @param current the view's B-Rep in the world frame.
  /// @param T_world_cam pose of the (left) camera in the world frame, as the robot reports it; with
  /// registration on, the view (current and pose) is first corrected onto the world model, and a view
  /// that does not fit within the bound is refused (facet::Error, ErrorCode::kRefused).
  /// @param hypotheses objects believed there, for the deletion rules; when empty and the recogniser
  /// stage is on, the stage's hypotheses from the last view are used.
  ViewReport integrate(const brep::BRep& current, const Eigen::Isometry3d& T_world_cam,
                       const std::vector<scene::Hypothesis>& hypotheses = {}, double time_s = 0.0);
  /// The same with the organized cloud (camera frame, the sensor camera's grid) that `current` was
  /// reconstructed from: the classifier then also reads the cloud's depth (change::ChangeDetector::
  /// classify with measured depth), so a world surface measured where the world has it counts as there
  /// however the reconstruction cut it or left it out. A cloud of another size than the sensor's
  /// camera throws facet::Error (kInvalidArgument), the world untouched.
  ViewReport integrate(const brep::BRep& current, const recon::OrganizedCloud& cloud_cam,
                       const Eigen::Isometry3d& T_world_cam, const std::vector<scene::Hypothesis>& hypotheses = {},
                       double time_s = 0.0);
  /// The whole per-view job: reconstructs the organized cloud (camera frame) with
  /// config().reconstruction, then integrates the result and the cloud as above. Equally transactional.
  ViewReport integrate(const recon::OrganizedCloud& cloud_cam, const Eigen::Isometry3d& T_world_cam,
                       const std::vector<scene::Hypothesis>& hypotheses = {}, double time_s = 0.0);

  const brep::BRep& world() const;
  /// φ(W) and φ(C) of the last view integrate projected (W as it was before that view's update),
  /// e.g. for an overlay picture without projecting again.
  const scene::Projection& lastWorldProjection() const;
  const scene::Projection& lastCurrentProjection() const;
  /// The last view's B-Rep as it was integrated: moved onto the world by its registration's
  /// correction (ViewReport::registration), the caller's B-Rep itself where there was none.
  const brep::BRep& lastCurrent() const;
  void setWorld(brep::BRep world);  ///< replaces the world model (validated first)
  const TrackerConfig& config() const;
  std::uint32_t views() const;
  /// The recogniser stage's hypotheses (after the last view; empty when the stage is off).
  const std::vector<recog::Recognition>& recognitions() const;
  /// The Vulkan device projecting, or "cpu-reference" (with the reason when it is a fallback).
  std::string projectorName() const;

  /// The whole state, so that a controller that restarts goes on where it stopped: the world, the
  /// face history (aging, the companion rule), the recogniser stage's hypotheses with their IDs and
  /// view counts, the next hypothesis ID, the view count, and the configuration's identity (its
  /// document, stateConfigJson, and a hash of it). A tracker loaded from the file integrates the next
  /// view exactly as the tracker that saved it would have: the same sets, the same world, byte for
  /// byte. Atomic (temporary file + rename): a crash leaves the old or the new file, never a mix.
  /// Throws facet::Error (kInvalidFile) when the file cannot be written.
  void save(const std::filesystem::path& path) const;
  /// Reads a state file written by save(); also a plain world B-Rep file (brep::save), which starts
  /// a fresh history as setWorld does. Throws facet::Error (kInvalidFile) naming the file and the
  /// field on a corrupt or truncated file, a state of another format version, a face history or a
  /// hypothesis that does not fit the world or the object database, or a state written by a tracker
  /// of another configuration (naming the first field that differs); the tracker is then left
  /// exactly as it was.
  void load(const std::filesystem::path& path);
  /// The state document save() writes (what it writes, without the file).
  std::string stateJson() const;
  /// The configuration's identity as the state file holds it: sensor, change, update,
  /// reconstruction, registration, recogniser parameters, the working surface and the object
  /// database's model names (not the projector: both backends give the same results).
  std::string stateConfigJson() const;

 private:
  void loadState(const std::filesystem::path& path);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace facet
