#pragma once
/// @file
/// The projectors: φ(B, T, L) rasterises B-Rep faces into face-ID and depth buffers under the sensor
/// limits, on Vulkan (any Vulkan 1.2 device; Mesa's lavapipe on the CPU when there is no GPU) or on the
/// CPU reference. makeProjector() chooses once; callers use the Projector interface.

#include <facet/gpu/projection.hpp>

#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace facet::gpu {

/// Which implementation of φ runs. Both give the same buffers (tests check them against each other).
enum class Backend {
  kVulkan,  ///< the Vulkan rasteriser: a GPU, or Mesa's lavapipe on the CPU
  kCpu,     ///< the CPU reference rasteriser (projectReference): no GPU stack needed, slower
};
const char* toString(Backend backend);               ///< "vulkan", "cpu"
Backend backendFromString(const std::string& name);  ///< the inverse; throws facet::Error naming the text

struct ProjectorOptions {
  Backend backend = Backend::kVulkan;
  /// With kVulkan, when no Vulkan device can be opened: false (default) makes makeProjector throw
  /// facet::Error saying why; true falls back to the CPU reference (same results, slower; the
  /// projector's deviceName() says so and why).
  bool cpu_fallback = false;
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
  /// Triangles the last project / projectPair call drew, per camera pass (faces outside the view
  /// are culled before drawing).
  std::uint64_t triangles_drawn = 0;
};

/// φ(B, T, L) behind one interface. Callers hold a Projector made by makeProjector() and never branch
/// on the backend.
class Projector {
 public:
  virtual ~Projector() = default;
  Projector(const Projector&) = delete;
  Projector& operator=(const Projector&) = delete;

  /// φ(brep, T_world_cam, limits). Throws facet::Error on a bad camera, limits or pose.
  scene::Projection project(const brep::BRep& brep, const sensor::StereoCamera& camera,
                            const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits);
  /// φ(W, T, L) and φ(C, T, L) together (one submission on Vulkan), as every view needs both.
  std::pair<scene::Projection, scene::Projection> projectPair(const brep::BRep& world, const brep::BRep& current,
                                                              const sensor::StereoCamera& camera,
                                                              const Eigen::Isometry3d& T_world_cam,
                                                              const sensor::SensorLimits& limits);
  /// The same into buffers the caller keeps from view to view, so a Vulkan view allocates nothing.
  void projectPair(const brep::BRep& world, const brep::BRep& current, const sensor::StereoCamera& camera,
                   const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
                   scene::Projection& world_out, scene::Projection& current_out);

  /// φ(brep, T_k, L) for every pose T_k (a planner's candidate views) into out[k] (resized to the
  /// number of poses; its buffers are reused from call to call). On Vulkan the views are drawn side
  /// by side into one atlas image in one submission (several when the views outgrow a 4096² atlas);
  /// the CPU reference projects them one after the other. Throws facet::Error on a bad camera,
  /// limits or pose (naming the pose's index).
  void projectMany(const brep::BRep& brep, const sensor::StereoCamera& camera,
                   const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
                   std::vector<scene::Projection>& out);

  virtual Backend backend() const = 0;
  /// The device ("llvmpipe (LLVM 15.0.6, 256 bits)", ...) or "cpu-reference", with the reason when
  /// the CPU reference stands in for Vulkan.
  virtual std::string deviceName() const = 0;
  /// True once a call failed with VK_ERROR_DEVICE_LOST: every later call throws; make a new Projector.
  virtual bool deviceLost() const { return false; }
  virtual ProjectorStats stats() const { return {}; }
  /// Validation-layer messages recorded so far (empty unless options.validation, and on the CPU).
  virtual std::vector<std::string> validationMessages() const { return {}; }

 protected:
  Projector() = default;
  /// φ of models[k] into *out[k], for one or two models seen from the same pose.
  virtual void run(std::span<const brep::BRep* const> models, const sensor::StereoCamera& camera,
                   const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
                   std::span<scene::Projection* const> out) = 0;
  /// φ of one model from every pose into out[k] (sized by the caller); by default one run() per pose.
  virtual void runMany(const brep::BRep& model, const sensor::StereoCamera& camera,
                       const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
                       std::vector<scene::Projection>& out);
};

/// The projector that `options` asks for, the fallback included. Throws facet::Error (code kBackend)
/// when Vulkan is asked for, cannot be opened and options.cpu_fallback is false.
std::unique_ptr<Projector> makeProjector(const ProjectorOptions& options = {});

/// The Vulkan rasteriser; it applies the sensor limits in the fragment stage. Runs on any Vulkan 1.2
/// device. Vulkan stays behind a PIMPL: no Vulkan type appears in this header.
class VulkanProjector final : public Projector {
 public:
  /// Creates the Vulkan instance and device. Throws facet::Error (kBackend) when there is no Vulkan
  /// device (the message names the package to install) or the device lacks what the projector needs.
  explicit VulkanProjector(const ProjectorOptions& options = {});
  ~VulkanProjector() override;

  Backend backend() const override { return Backend::kVulkan; }
  std::string deviceName() const override;
  bool deviceLost() const override;
  ProjectorStats stats() const override;
  std::vector<std::string> validationMessages() const override;

 private:
  void run(std::span<const brep::BRep* const> models, const sensor::StereoCamera& camera,
           const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
           std::span<scene::Projection* const> out) override;
  void runMany(const brep::BRep& model, const sensor::StereoCamera& camera,
               const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
               std::vector<scene::Projection>& out) override;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The CPU reference rasteriser (projectReference) behind the same interface.
class CpuProjector final : public Projector {
 public:
  /// @param fallback_reason why it stands in for Vulkan; empty when it was asked for.
  explicit CpuProjector(std::string fallback_reason = {}) : fallback_reason_(std::move(fallback_reason)) {}

  Backend backend() const override { return Backend::kCpu; }
  std::string deviceName() const override;

 private:
  void run(std::span<const brep::BRep* const> models, const sensor::StereoCamera& camera,
           const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
           std::span<scene::Projection* const> out) override;
  std::string fallback_reason_;
  struct Cache;  // per model slot: the last model's triangles and the rasteriser's buffers
  std::shared_ptr<Cache> cache_;
};

}  // namespace facet::gpu
