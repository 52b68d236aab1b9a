#pragma once
/// @file
/// The Vulkan projector: rasterises B-Rep faces into face-ID and depth buffers and applies the
/// sensor limits in the fragment stage. Runs on any Vulkan 1.2 device; Mesa's lavapipe on the CPU when
/// there is no GPU. Vulkan stays behind a PIMPL: no Vulkan type appears in this header.

#include <facet/gpu/projection.hpp>

#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace facet::gpu {

struct ProjectorOptions {
  /// Pick the first device whose name contains this text (e.g. "llvmpipe"); empty: a real GPU if
  /// present, else lavapipe. The environment variable FACET_VK_DEVICE overrides it.
  std::string device_name;
  /// Enable VK_LAYER_KHRONOS_validation and record its messages (tests turn it on). The
  /// environment variable FACET_VK_VALIDATION=1 turns it on too; FACET_VK_VALIDATION=fatal also makes
  /// a call that caused a message throw facet::Error with it.
  bool validation = false;
};

struct ProjectorStats {
  std::uint64_t allocations = 0;  ///< vkAllocateMemory calls so far
  std::uint64_t submissions = 0;  ///< vkQueueSubmit calls so far
};

class Projector {
 public:
  /// Creates the Vulkan instance and device. Throws facet::Error when there is no Vulkan device
  /// (the message names the package to install) or the device lacks what the projector needs.
  explicit Projector(const ProjectorOptions& options = {});
  ~Projector();
  Projector(Projector&&) noexcept;
  Projector& operator=(Projector&&) noexcept;
  Projector(const Projector&) = delete;
  Projector& operator=(const Projector&) = delete;

  /// φ(brep, T_world_cam, limits). Throws facet::Error on a bad camera, limits or pose.
  Projection project(const brep::BRep& brep, const sensor::StereoCamera& camera,
                     const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits);

  /// φ(W, T, L) and φ(C, T, L) in one submission, as every view needs both.
  std::pair<Projection, Projection> projectPair(const brep::BRep& world, const brep::BRep& current,
                                                const sensor::StereoCamera& camera,
                                                const Eigen::Isometry3d& T_world_cam,
                                                const sensor::SensorLimits& limits);
  /// The same into buffers the caller keeps from view to view, so a view allocates nothing.
  void projectPair(const brep::BRep& world, const brep::BRep& current, const sensor::StereoCamera& camera,
                   const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits, Projection& world_out,
                   Projection& current_out);

  std::string deviceName() const;
  /// True once a call failed with VK_ERROR_DEVICE_LOST: every later call throws; make a new Projector.
  bool deviceLost() const;
  ProjectorStats stats() const;
  /// Validation-layer messages recorded so far (empty unless options.validation).
  std::vector<std::string> validationMessages() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace facet::gpu
