#pragma once
// Internal to the gpu module: the Vulkan projector's state (VulkanProjector::Impl), shared by its two
// files: projector_resources.cpp creates and grows the device objects (passes, pipelines, descriptors,
// the slots' images and buffers, the uploads); projector.cpp records, submits and reads back.
#include <array>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "core/worker.hpp"
#include "facet/gpu/projector.hpp"
#include "gpu/mesh.hpp"
#include "gpu/vk_context.hpp"

namespace facet::gpu {

struct VulkanProjector::Impl {
  static constexpr VkFormat kPackedFormat = VK_FORMAT_R32_UINT;
  static constexpr VkFormat kZBufferFormat = VK_FORMAT_D32_SFLOAT;
  static constexpr VkDeviceSize kMinBuffer = 256;
  static constexpr std::uint32_t kFaceBits = 27;  // face index bits of a packed pixel; flags above
  static constexpr std::uint32_t kFaceMask = (1u << kFaceBits) - 1u;
  // The atlas of projectMany stays within 4096 x 4096 pixels, the size every Vulkan device supports
  // for a framebuffer and a 2D image; more views than fit go into further submissions.
  static constexpr int kAtlasMax = 4096;

  struct Push {             // shared by raster.vert and limits.frag (128 bytes, the guaranteed minimum)
    float T_cam_world[16];  // column-major
    float intrinsics[4];
    float viewport[4];
    float range[4];
    float stereo[4];
  };
  static_assert(sizeof(Push) == 128);

  struct Slot {
    vk::Image packed, zbuffer, right_zbuffer;
    VkFramebuffer left_fb = VK_NULL_HANDLE;
    VkFramebuffer right_fb = VK_NULL_HANDLE;
    vk::Buffer positions, vertex_face, indices, normals, out_packed, out_depth;
    VkDescriptorSet set = VK_NULL_HANDLE;
    std::uint32_t index_count = 0;
    // Triangles of the last model drawn in this slot, reused while the same B-Rep comes again.
    std::uint64_t mesh_revision = 0;
    bool descriptors_stale = true;  // a buffer or image they name was replaced
    std::size_t degenerate_faces = 0;
    std::vector<brep::FaceId> ids;                           // face index -> ID
    std::vector<internal::ProjectionMesh::FaceRange> faces;  // the mesh's faces: index runs and spheres
    // What a view draws: (first index, count) runs of the faces inside the view (all of them in an atlas).
    std::vector<std::pair<std::uint32_t, std::uint32_t>> runs;
  };

  vk::Context ctx;
  bool lost = false;  // a call failed with VK_ERROR_DEVICE_LOST
  VkRenderPass left_pass = VK_NULL_HANDLE;
  VkRenderPass right_pass = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VkPipeline left_pipeline = VK_NULL_HANDLE;
  VkPipeline right_pipeline = VK_NULL_HANDLE;
  VkSampler sampler = VK_NULL_HANDLE;
  VkDescriptorPool pool = VK_NULL_HANDLE;
  VkCommandPool command_pool = VK_NULL_HANDLE;
  VkCommandBuffer cmd = VK_NULL_HANDLE;
  VkFence fence = VK_NULL_HANDLE;
  int width = 0;
  int height = 0;
  std::array<Slot, 2> slots;
  // The batch of views of projectMany: one atlas of atlas_w x atlas_h pixels, views side by side.
  Slot atlas;
  int atlas_w = 0;
  int atlas_h = 0;
  // The triangles of the model being uploaded, kept so that a new model each view allocates nothing.
  internal::ProjectionMesh mesh;
  internal::MeshScratch mesh_scratch;
  std::uint64_t triangles_drawn = 0;  // by the last project / projectPair
  // Where the machine has a second hardware thread, the readback of projectPair's two models runs on two.
  std::unique_ptr<core::Worker> worker = core::Worker::ifSecondCore();

  // ---- the device objects (projector_resources.cpp) ----

  explicit Impl(const ProjectorOptions& options);
  ~Impl() { release(); }

  template <typename T, typename F>
  void destroyHandle(T& handle, F destroy) {
    if (handle != VK_NULL_HANDLE) destroy(ctx.device(), handle, nullptr);
    handle = VK_NULL_HANDLE;
  }
  void release();
  void destroyImages(Slot& s);
  void createPasses();
  void createPipelines();
  VkPipeline createPipeline(VkShaderModule vert, VkShaderModule frag, VkRenderPass pass, std::uint32_t colors);
  void createDescriptors();
  void createCommands();
  VkFramebuffer framebuffer(VkRenderPass pass, std::initializer_list<VkImageView> views, int w, int h);
  void ensureImages(int w, int h);
  void createImages();
  void createSlotImages(Slot& s, int width_px, int height_px);
  void prepareRightZBuffers(std::initializer_list<Slot*> fresh);
  void ensureAtlas(int w, int h);
  bool ensureBuffer(vk::Buffer& b, VkDeviceSize bytes, VkBufferUsageFlags usage);
  void upload(Slot& s, const brep::BRep& model, const Eigen::Isometry3d& T_cam_world);
  void uploadMesh(Slot& s, const brep::BRep& model, std::size_t views);
  void writeNormals(Slot& s, const brep::BRep& model, const Eigen::Matrix3d& R_cam_world, std::size_t view);
  void writeDescriptors(Slot& s);

  // ---- recording, submission and readback (projector.cpp) ----

  void beginCommands();
  // One view drawn at (x, y) of the framebuffer; `instance` picks its block of normals.
  struct Tile {
    int x = 0, y = 0;
    Push push{};
  };
  void draw(const Slot& s, VkRenderPass pass, VkFramebuffer fb, VkPipeline pipeline, int area_w, int area_h, int tile_w,
            int tile_h, std::span<const Tile> tiles, std::uint32_t clears_count);
  static Push basePush(const sensor::StereoCamera& camera, const sensor::SensorLimits& limits, std::size_t faces);
  static void setPose(Push& push, const Eigen::Isometry3d& T_cam_world);
  void recordTiles(Slot& s, const sensor::StereoCamera& camera, std::span<const Eigen::Isometry3d> T_cam_world,
                   std::span<Tile> tiles, const sensor::SensorLimits& limits, int area_w, int area_h);
  static void cull(Slot& s, const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_cam_world);
  void record(Slot& s, const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_cam_world,
              const sensor::SensorLimits& limits);
  void readBack(const Slot& s, const sensor::SensorLimits& limits, scene::Projection& p) const;
  static void sizeOutput(const Slot& s, int w, int h, scene::Projection& p);
  void readBackTile(const Slot& s, const sensor::SensorLimits& limits, int x0, int y0, int stride, int w, int h,
                    scene::Projection& p) const;
  void run(std::span<const brep::BRep* const> models, const sensor::StereoCamera& camera,
           const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
           std::span<scene::Projection* const> out);
  void runMany(const brep::BRep& model, const sensor::StereoCamera& camera,
               const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
               std::vector<scene::Projection>& out);
  void runBatch(const brep::BRep& model, const sensor::StereoCamera& camera,
                const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
                scene::Projection* out);
  void submitForHost();
  void runOnDevice(std::span<const brep::BRep* const> models, const sensor::StereoCamera& camera,
                   const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
                   std::span<scene::Projection* const> out);
};

}  // namespace facet::gpu
