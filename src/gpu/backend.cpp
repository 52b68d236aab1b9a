// The Projector interface's shared calls, the CPU backend, and the one place that picks a backend.
#include <fmt/format.h>

#include "facet/core/error.hpp"
#include "facet/gpu/projector.hpp"
#include "gpu/mesh.hpp"

#include <array>

namespace facet::gpu {

const char* toString(Backend backend) {
  switch (backend) {
    case Backend::kVulkan:
      return "vulkan";
    case Backend::kCpu:
      return "cpu";
  }
  return "unknown";
}

Backend backendFromString(const std::string& name) {
  if (name == "vulkan") return Backend::kVulkan;
  if (name == "cpu") return Backend::kCpu;
  throw Error(fmt::format("projector backend '{}' is not one of: vulkan, cpu", name));
}

scene::Projection Projector::project(const brep::BRep& brep, const sensor::StereoCamera& camera,
                                     const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits) {
  scene::Projection p;
  const std::array<const brep::BRep*, 1> models{&brep};
  const std::array<scene::Projection*, 1> out{&p};
  run(models, camera, T_world_cam, limits, out);
  return p;
}

std::pair<scene::Projection, scene::Projection> Projector::projectPair(const brep::BRep& world,
                                                                       const brep::BRep& current,
                                                                       const sensor::StereoCamera& camera,
                                                                       const Eigen::Isometry3d& T_world_cam,
                                                                       const sensor::SensorLimits& limits) {
  std::pair<scene::Projection, scene::Projection> out;
  projectPair(world, current, camera, T_world_cam, limits, out.first, out.second);
  return out;
}

void Projector::projectPair(const brep::BRep& world, const brep::BRep& current, const sensor::StereoCamera& camera,
                            const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
                            scene::Projection& world_out, scene::Projection& current_out) {
  const std::array<const brep::BRep*, 2> models{&world, &current};
  const std::array<scene::Projection*, 2> out{&world_out, &current_out};
  run(models, camera, T_world_cam, limits, out);
}

void Projector::projectMany(const brep::BRep& brep, const sensor::StereoCamera& camera,
                            const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
                            std::vector<scene::Projection>& out) {
  for (std::size_t k = 0; k < T_world_cam.size(); ++k) {
    if (!T_world_cam[k].matrix().allFinite()) {
      throw Error(fmt::format("projectMany: pose {} is not finite", k), ErrorCode::kInvalidArgument);
    }
  }
  out.resize(T_world_cam.size());
  if (!T_world_cam.empty()) runMany(brep, camera, T_world_cam, limits, out);
}

void Projector::runMany(const brep::BRep& model, const sensor::StereoCamera& camera,
                        const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
                        std::vector<scene::Projection>& out) {
  for (std::size_t k = 0; k < T_world_cam.size(); ++k) {
    try {
      const std::array<const brep::BRep*, 1> models{&model};
      const std::array<scene::Projection*, 1> outs{&out[k]};
      run(models, camera, T_world_cam[k], limits, outs);
    } catch (const Error& e) {
      throw e.withContext(fmt::format("projectMany: pose {}", k));
    }
  }
}

std::string CpuProjector::deviceName() const {
  return fallback_reason_.empty() ? std::string("cpu-reference")
                                  : fmt::format("cpu-reference (fallback: {})", fallback_reason_);
}

struct CpuProjector::Cache {
  struct Slot {
    std::uint64_t revision = 0;  // of the model whose mesh this is; 0: none
    internal::ProjectionMesh mesh;
    internal::ReferenceRasteriser rasteriser;
  };
  std::array<Slot, 2> slots;
  internal::MeshScratch scratch;
};

void CpuProjector::run(std::span<const brep::BRep* const> models, const sensor::StereoCamera& camera,
                       const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
                       std::span<scene::Projection* const> out) {
  internal::checkArguments(camera, T_world_cam, limits);
  if (!cache_) cache_ = std::make_shared<Cache>();
  for (std::size_t k = 0; k < models.size(); ++k) {
    // A model seen again (same revision) keeps its triangles, as on Vulkan.
    Cache::Slot& slot = cache_->slots[k];
    if (slot.revision != models[k]->revision() || models[k]->revision() == 0) {
      slot.revision = 0;
      internal::buildMesh(*models[k], slot.mesh, cache_->scratch);
      slot.revision = models[k]->revision();
    }
    slot.rasteriser.project(slot.mesh, *models[k], camera, T_world_cam, limits, *out[k]);
  }
}

std::unique_ptr<Projector> makeProjector(const ProjectorOptions& options) {
  if (options.backend == Backend::kCpu) return std::make_unique<CpuProjector>();
  try {
    return std::make_unique<VulkanProjector>(options);
  } catch (const Error& e) {
    if (!options.cpu_fallback) {
      throw e.withContext("no Vulkan projector (ProjectorOptions::cpu_fallback runs on the CPU reference instead)");
    }
    return std::make_unique<CpuProjector>(e.what());
  }
}

}  // namespace facet::gpu
