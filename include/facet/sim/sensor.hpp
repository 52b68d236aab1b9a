#pragma once
/// @file
/// The simulated ENSENSO N10: what the real camera would deliver for a scene, as an organized cloud in
/// the left camera's frame (recon::OrganizedCloud, NaN where nothing is measured).
///
/// Model, per pixel of the left camera (depth rendered by the projector, paper's φ without min size):
/// - a surface is measured only where the right camera sees it too (kStereoShadow) and the pattern
///   projector lights it; the projector sits between the two cameras, so what both cameras see it
///   lights as well, and the right-camera test stands for both;
/// - surfaces seen beyond `incidence_max` (kGrazing) or outside the working range are not measured;
/// - pixels within `border_px` of a depth discontinuity (a jump above `discontinuity_m` +
///   `discontinuity_per_m2`·z² between neighbours, or a measured/unmeasured border) are lost, as the
///   correlation window of the stereo matcher straddles two surfaces there;
/// - depth noise is Gaussian along the ray with σ(z) = depth_sigma_min_m + depth_sigma_k_per_m2 · z²,
///   divided by √frames_averaged (the paper averages several clouds per view);
/// - a fraction `speckle_fraction` of the measured pixels are outliers, their depth off by up to
///   ±`speckle_offset_max_m`, and `dropout_blobs` round patches of missing pixels are cut out;
/// - optionally (a consumer depth camera, calib/sim_consumer.json) the matcher gives up on grazing
///   surfaces earlier than the sensor's `incidence_max` (which the tracker still assumes): beyond
///   `incidence_max_deg` nothing is measured, and over the `incidence_ramp_deg` below it holes open
///   with a probability rising linearly to 1, as spatially coherent blobs (a smooth random field
///   thresholded), not as single pixels.
///
/// Who decides what is measured (`measurability`): with kPhi the first two points are the
/// projector's φ flags under the sensor's limits, the very model the classifier predicts with, so φ
/// is never wrong about the simulation. With kIndependent the sensor renders depth and face IDs with
/// the limits wide open and decides per pixel from its own geometry (the pixel's 3D point and its
/// face's normal), with its own tolerances:
/// - stereo: the point, moved into the right camera (the full T_left_right and the right camera's
///   own intrinsics), must face it and agree with a right-camera depth render within
///   `stereo_tol_m` + `stereo_tol_per_m2`·z² at one of the 2 × 2 pixels around its projection;
/// - incidence: measured with probability 1 up to `incidence_full_deg`, falling linearly to 0 at
///   `incidence_zero_deg`, as coherent holes (the random field above) after the border loss;
/// - range: the near and far limits are drawn per pixel, Gaussian (σ `range_sigma_m`) around the
///   sensor's range_min_m / range_max_m, so the range edges are ragged.
/// φ then errs both ways: it calls measurable a 55° wall the sensor left holes in, and out of reach
/// a 65° one the sensor measured.

#include <facet/brep/brep.hpp>
#include <facet/gpu/projector.hpp>
#include <facet/recon/cloud.hpp>
#include <facet/sensor/camera.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace facet::sim {

/// What decides whether a pixel is measured (see the file comment).
enum class Measurability {
  kPhi,          ///< the projector's φ flags under the sensor's limits (the classifier's own model)
  kIndependent,  ///< the simulated sensor's own geometry and tolerances (IndependentMeasurability)
};
std::string_view measurabilityName(Measurability m);  ///< "phi", "independent"

/// The independent model's parameters (Measurability::kIndependent).
struct IndependentMeasurability {
  double stereo_tol_m = 0.002;       ///< right-camera depth agreement at z = 0 ...
  double stereo_tol_per_m2 = 0.003;  ///< ... growing with z² (5 mm at 1 m)
  double incidence_full_deg = 50.0;  ///< measured with probability 1 up to this incidence ...
  double incidence_zero_deg = 70.0;  ///< ... falling linearly to 0 here
  double range_sigma_m = 0.03;       ///< spread of the per-pixel near / far limits around the nominal ones
};

struct SimSensorParams {
  double depth_sigma_min_m = 0.0002;     ///< σ floor of one frame
  double depth_sigma_k_per_m2 = 0.0012;  ///< σ growth with z² of one frame (≈ 1.4 mm at 1 m)
  int frames_averaged = 4;               ///< clouds averaged per view (σ / √n)
  int border_px = 2;                     ///< pixels lost on each side of a depth discontinuity
  double discontinuity_m = 0.01;         ///< neighbour depth jump counted as a discontinuity at z = 0 ...
  double discontinuity_per_m2 = 0.01;    ///< ... growing with z²
  double speckle_fraction = 0.001;       ///< share of measured pixels that are outliers
  double speckle_offset_max_m = 0.05;    ///< largest outlier depth error
  int dropout_blobs = 6;                 ///< round patches of missing pixels per view ...
  double dropout_radius_px = 4.0;        ///< ... of about this radius
  /// Grazing loss of the matcher, degrees between the surface normal and the ray. 0: the sensor's own
  /// limit (limits.incidence_max, 60° for the N10), nothing more; a value above it changes nothing.
  double incidence_max_deg = 0.0;
  /// Width of the soft grazing loss below the effective incidence limit, degrees; 0: a hard limit.
  double incidence_ramp_deg = 0.0;
  /// Cell size of the smooth random field that shapes the soft grazing holes, pixels.
  double incidence_hole_cell_px = 8.0;
  /// kPhi (default): φ decides; kIndependent: the sensor's own model, `independent` (incidence_max_deg
  /// and incidence_ramp_deg, φ-based, must stay 0 then).
  Measurability measurability = Measurability::kPhi;
  IndependentMeasurability independent;

  /// Throws facet::Error naming the field on a negative or non-finite value.
  void check() const;
};

/// Reads calib/sim_n10.json, calib/sim_consumer.json or calib/sim_n10_independent.json: {"name":
/// optional, "sensor": "ensenso_n10.json" (relative to the file), "noise": {fields of
/// SimSensorParams}, "measurability": optional "phi" | "independent", "independent": optional
/// {fields of IndependentMeasurability}}; throws facet::Error naming the file and field.
struct SimSensorConfig {
  sensor::SensorConfig sensor;
  SimSensorParams params;
  /// For reports: the file's "name", else its stem ("sim_n10"); "nominal" for nominalSimSensor().
  std::string name = "nominal";
};
SimSensorConfig loadSimSensorConfig(const std::filesystem::path& path);
/// Defaults: the nominal N10 and SimSensorParams{}.
SimSensorConfig nominalSimSensor();

/// One simulated capture.
struct Capture {
  recon::OrganizedCloud cloud;      ///< left camera frame, metres; intrinsics filled
  std::vector<brep::FaceId> truth;  ///< scene face measured at each pixel, kNoFace where none
  std::size_t measured = 0;         ///< valid pixels
  std::size_t speckles = 0;
  double render_ms = 0.0;
};

class SimulatedN10 {
 public:
  /// Opens the projector that `projector` asks for (gpu::makeProjector); throws facet::Error as it does.
  explicit SimulatedN10(SimSensorConfig config = nominalSimSensor(), const gpu::ProjectorOptions& projector = {});
  ~SimulatedN10();
  SimulatedN10(SimulatedN10&&) noexcept;
  SimulatedN10& operator=(SimulatedN10&&) noexcept;

  /// Captures `scene` (world frame) from the left camera at T_world_cam; `seed` drives the noise.
  Capture capture(const brep::BRep& scene, const Eigen::Isometry3d& T_world_cam, std::uint64_t seed);

  /// φ of any B-Rep from T_world_cam under `limits` on the sensor's projector (for pictures).
  scene::Projection render(const brep::BRep& brep, const Eigen::Isometry3d& T_world_cam,
                           const sensor::SensorLimits& limits);

  const SimSensorConfig& config() const;
  std::string deviceName() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace facet::sim
