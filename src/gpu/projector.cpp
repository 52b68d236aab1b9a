// The Vulkan projector. Per model ("slot"), its faces inside the view (culled by bounding spheres
// on the CPU, so a view's cost follows what it sees): a depth-only raster pass from the right camera, then a
// raster pass from the left camera whose fragment shader applies the sensor limits (range,
// incidence, stereo check against the right camera's z-buffer) and writes face index | flags; that
// and the z-buffer are copied into host-visible buffers. The CPU readback, which visits every
// pixel anyway to map face indices to IDs, counts measurable pixels per face and applies the
// minimum-size rule. Both models go into one command buffer and one submission; buffers and images
// are reused across calls and grow only when a model or the image outgrows them.
//
// Why not compute shaders for the limits: lavapipe runs compute dispatches on one thread, which made
// them half the time of a view (about 10 ms of 21 ms per model at 752 x 480), while fragment
// shading runs on all raster threads.
#include "facet/gpu/projector.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <span>

#include "facet/core/error.hpp"
#include "gpu/projector_impl.hpp"

namespace facet::gpu {

void VulkanProjector::Impl::beginCommands() {
  FACET_VK_CHECK(vkResetCommandBuffer(cmd, 0));
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  FACET_VK_CHECK(vkBeginCommandBuffer(cmd, &bi));
}

// A pass over the framebuffer's area_w x area_h pixels, the model drawn once per tile into its
// tile_w x tile_h viewport (one tile covering everything for a single view).
void VulkanProjector::Impl::draw(const Slot& s, VkRenderPass pass, VkFramebuffer fb, VkPipeline pipeline, int area_w,
                                 int area_h, int tile_w, int tile_h, std::span<const Tile> tiles,
                                 std::uint32_t clears_count) {
  std::array<VkClearValue, 2> clears{};
  if (clears_count == 2) {
    clears[0].color.uint32[0] = 0xFFFFFFFFu;
    clears[1].depthStencil = {1.0f, 0};
  } else {
    clears[0].depthStencil = {1.0f, 0};
  }
  VkRenderPassBeginInfo rbi{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
  rbi.renderPass = pass;
  rbi.framebuffer = fb;
  rbi.renderArea = {{0, 0}, {static_cast<std::uint32_t>(area_w), static_cast<std::uint32_t>(area_h)}};
  rbi.clearValueCount = clears_count;
  rbi.pClearValues = clears.data();
  vkCmdBeginRenderPass(cmd, &rbi, VK_SUBPASS_CONTENTS_INLINE);
  if (s.index_count > 0) {
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, layout, 0, 1, &s.set, 0, nullptr);
    std::array<VkBuffer, 2> vbufs{s.positions.buffer, s.vertex_face.buffer};
    std::array<VkDeviceSize, 2> offsets{0, 0};
    vkCmdBindVertexBuffers(cmd, 0, 2, vbufs.data(), offsets.data());
    vkCmdBindIndexBuffer(cmd, s.indices.buffer, 0, VK_INDEX_TYPE_UINT32);
    for (std::size_t t = 0; t < tiles.size(); ++t) {
      const Tile& tile = tiles[t];
      VkViewport vp{static_cast<float>(tile.x),
                    static_cast<float>(tile.y),
                    static_cast<float>(tile_w),
                    static_cast<float>(tile_h),
                    0.0f,
                    1.0f};
      VkRect2D sc{{tile.x, tile.y}, {static_cast<std::uint32_t>(tile_w), static_cast<std::uint32_t>(tile_h)}};
      vkCmdSetViewport(cmd, 0, 1, &vp);
      vkCmdSetScissor(cmd, 0, 1, &sc);
      vkCmdPushConstants(cmd, layout, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(Push),
                         &tile.push);
      for (const auto& [first, count] : s.runs) {  // instance t: its block of normals
        vkCmdDrawIndexed(cmd, count, 1, first, 0, static_cast<std::uint32_t>(t));
      }
    }
  }
  vkCmdEndRenderPass(cmd);
}

// The push constants every view of this camera and these limits shares (the pose is set per pass).
VulkanProjector::Impl::Push VulkanProjector::Impl::basePush(const sensor::StereoCamera& camera,
                                                            const sensor::SensorLimits& limits, std::size_t faces) {
  const sensor::PinholeCamera& cam = camera.left;
  Push push{};
  push.intrinsics[0] = static_cast<float>(cam.fx);
  push.intrinsics[1] = static_cast<float>(cam.fy);
  push.intrinsics[2] = static_cast<float>(cam.cx);
  push.intrinsics[3] = static_cast<float>(cam.cy);
  push.viewport[0] = static_cast<float>(cam.width);
  push.viewport[1] = static_cast<float>(cam.height);
  push.viewport[2] = static_cast<float>(internal::kNear_m);
  push.viewport[3] = static_cast<float>(internal::kFar_m);
  push.range[0] = static_cast<float>(limits.range_min_m);
  push.range[1] = static_cast<float>(limits.range_max_m);
  push.range[2] = static_cast<float>(std::cos(limits.incidence_max_rad));
  push.range[3] = static_cast<float>(camera.baseline_m());
  push.stereo[0] = static_cast<float>(limits.stereo_depth_tol_m);
  push.stereo[1] = limits.stereo_check ? 1.0f : 0.0f;
  push.stereo[2] = static_cast<float>(faces);  // exact below 2^24 faces
  push.stereo[3] = 0.0f;
  return push;
}

void VulkanProjector::Impl::setPose(Push& push, const Eigen::Isometry3d& T_cam_world) {
  const Eigen::Matrix4f m = T_cam_world.matrix().cast<float>();
  std::memcpy(push.T_cam_world, m.data(), sizeof(push.T_cam_world));
}

// The right pass (stereo check) and the left pass for every tile, then the copies of the used
// area_w x area_h pixels into the slot's host buffers.
void VulkanProjector::Impl::recordTiles(Slot& s, const sensor::StereoCamera& camera,
                                        std::span<const Eigen::Isometry3d> T_cam_world, std::span<Tile> tiles,
                                        const sensor::SensorLimits& limits, int area_w, int area_h) {
  const int w = camera.left.width, h = camera.left.height;
  if (limits.stereo_check) {
    for (std::size_t t = 0; t < tiles.size(); ++t)
      setPose(tiles[t].push, camera.T_left_right.inverse() * T_cam_world[t]);
    draw(s, right_pass, s.right_fb, right_pipeline, area_w, area_h, w, h, tiles, 1);
  }
  for (std::size_t t = 0; t < tiles.size(); ++t) setPose(tiles[t].push, T_cam_world[t]);
  draw(s, left_pass, s.left_fb, left_pipeline, area_w, area_h, w, h, tiles, 2);
  VkBufferImageCopy region{};
  region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  region.imageExtent = {static_cast<std::uint32_t>(area_w), static_cast<std::uint32_t>(area_h), 1};
  vkCmdCopyImageToBuffer(cmd, s.packed.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, s.out_packed.buffer, 1, &region);
  region.imageSubresource.aspectMask = VK_IMAGE_ASPECT_DEPTH_BIT;
  vkCmdCopyImageToBuffer(cmd, s.zbuffer.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, s.out_depth.buffer, 1, &region);
}

// The runs of s's faces whose spheres reach into the view of the left or the right camera (the
// right one sits baseline_m along the left camera's +x); faces outside both are not drawn, so a
// view's cost follows what it sees rather than the world's size.
void VulkanProjector::Impl::cull(Slot& s, const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_cam_world) {
  const sensor::PinholeCamera& cam = camera.left;
  const Eigen::Matrix4f T = T_cam_world.matrix().cast<float>();
  const auto b = static_cast<float>(camera.baseline_m());
  // The four side planes through the camera centre, normals pointing into the view: x >= x_lo z, ...
  const auto plane = [](float nx, float ny, float nz) { return Eigen::Vector3f(nx, ny, nz).normalized(); };
  const std::array<Eigen::Vector3f, 4> sides{
      plane(1.0f, 0.0f, static_cast<float>((0.5 + cam.cx) / cam.fx)),
      plane(-1.0f, 0.0f, static_cast<float>((cam.width - 0.5 - cam.cx) / cam.fx)),
      plane(0.0f, 1.0f, static_cast<float>((0.5 + cam.cy) / cam.fy)),
      plane(0.0f, -1.0f, static_cast<float>((cam.height - 0.5 - cam.cy) / cam.fy))};
  const auto near = static_cast<float>(internal::kNear_m);
  // A draw costs lavapipe more than a few hundred triangles do: culled faces between two drawn ones
  // are drawn anyway when they are few, which keeps a view to a few dozen draws.
  const std::uint32_t gap_max = std::max<std::uint32_t>(3 * 1024, s.index_count / 32);
  s.runs.clear();
  for (const auto& f : s.faces) {
    const Eigen::Vector3f c = T.topLeftCorner<3, 3>() * f.center + T.topRightCorner<3, 1>();
    bool inside = c.z() >= near - f.radius;
    for (const Eigen::Vector3f& n : sides) {
      // In the left camera's frame, or in the right camera's (the point moved by −baseline in x).
      const float d = n.dot(c);
      inside = inside && (d >= -f.radius || d - n.x() * b >= -f.radius);
    }
    if (!inside) continue;
    if (!s.runs.empty() && f.first - (s.runs.back().first + s.runs.back().second) <= gap_max) {
      s.runs.back().second = f.first + f.count - s.runs.back().first;
    } else {
      s.runs.emplace_back(f.first, f.count);
    }
  }
}

// One model: faces outside the view culled, then its passes and copies.
void VulkanProjector::Impl::record(Slot& s, const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_cam_world,
                                   const sensor::SensorLimits& limits) {
  cull(s, camera, T_cam_world);
  for (const auto& run : s.runs) triangles_drawn += run.second / 3;
  std::array<Tile, 1> tiles{Tile{0, 0, basePush(camera, limits, s.ids.size())}};
  const std::array<Eigen::Isometry3d, 1> poses{T_cam_world};
  recordTiles(s, camera, poses, tiles, limits, width, height);
}

// Face indices to IDs, flags, per-face counts and the minimum-size rule, in one pass over the
// pixels plus one over the pixels of too-small faces.
void VulkanProjector::Impl::readBack(const Slot& s, const sensor::SensorLimits& limits, scene::Projection& p) const {
  readBackTile(s, limits, 0, 0, width, width, height, p);
}

// The output's buffers for a w x h view of the slot's model (the only step of a readback that may
// allocate, and throw).
void VulkanProjector::Impl::sizeOutput(const Slot& s, int w, int h, scene::Projection& p) {
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  p.width = w;
  p.height = h;
  p.face_id.resize(n);
  p.depth_m.resize(n);
  p.flags.resize(n);
  p.face_pixels.assign(s.ids.size(), 0);
  p.degenerate_faces = s.degenerate_faces;
}

// The w x h view at (x0, y0) of a slot whose host buffers hold rows of `stride` pixels.
void VulkanProjector::Impl::readBackTile(const Slot& s, const sensor::SensorLimits& limits, int x0, int y0, int stride,
                                         int w, int h, scene::Projection& p) const {
  sizeOutput(s, w, h, p);
  const auto* packed_all = static_cast<const std::uint32_t*>(s.out_packed.mapped);
  const auto* zbuffer_all = static_cast<const float*>(s.out_depth.mapped);
  // Inverse of raster.vert's depth mapping d = f (z - n) / (z (f - n)), in double: d is close to 1.
  const double near = internal::kNear_m, far = internal::kFar_m;
  // Row j of the view starts at this place of the host buffers.
  const auto row = [&](int j) {
    return static_cast<std::size_t>(y0 + j) * static_cast<std::size_t>(stride) + static_cast<std::size_t>(x0);
  };
  std::size_t k = 0;
  for (int j = 0; j < h; ++j) {
    const std::uint32_t* packed = packed_all + row(j);
    const float* zbuffer = zbuffer_all + row(j);
    for (int i = 0; i < w; ++i, ++k) {
      const std::uint32_t v = packed[i];
      if (v == 0xFFFFFFFFu) {
        p.face_id[k] = brep::kNoFace;
        p.depth_m[k] = std::numeric_limits<float>::infinity();
        p.flags[k] = 0;
        continue;
      }
      p.depth_m[k] = static_cast<float>(far * near / (far - static_cast<double>(zbuffer[i]) * (far - near)));
      const std::uint32_t f = v & kFaceMask;
      const auto flags = static_cast<std::uint8_t>(v >> kFaceBits);
      p.face_id[k] = s.ids[f];
      p.flags[k] = flags;
      if (flags & scene::kMeasurable) ++p.face_pixels[f];
    }
  }
  const auto min_pixels = static_cast<std::uint32_t>(limits.min_face_pixels);
  if (std::none_of(p.face_pixels.begin(), p.face_pixels.end(),
                   [&](std::uint32_t c) { return c > 0 && c < min_pixels; })) {
    return;
  }
  k = 0;
  for (int j = 0; j < h; ++j) {
    const std::uint32_t* packed = packed_all + row(j);
    for (int i = 0; i < w; ++i, ++k) {
      if ((p.flags[k] & scene::kMeasurable) && p.face_pixels[packed[i] & kFaceMask] < min_pixels)
        p.flags[k] = scene::kTooSmall;
    }
  }
}

void VulkanProjector::Impl::run(std::span<const brep::BRep* const> models, const sensor::StereoCamera& camera,
                                const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
                                std::span<scene::Projection* const> out) {
  if (lost) throw Error("projector: the Vulkan device was lost; create a new Projector", ErrorCode::kBackend);
  try {
    runOnDevice(models, camera, T_world_cam, limits, out);
  } catch (const vk::DeviceLost&) {
    lost = true;
    throw;
  }
}

void VulkanProjector::Impl::runMany(const brep::BRep& model, const sensor::StereoCamera& camera,
                                    const std::vector<Eigen::Isometry3d>& T_world_cam,
                                    const sensor::SensorLimits& limits, std::vector<scene::Projection>& out) {
  if (lost) throw Error("projector: the Vulkan device was lost; create a new Projector", ErrorCode::kBackend);
  for (std::size_t k = 0; k < T_world_cam.size(); ++k) {
    try {
      internal::checkArguments(camera, T_world_cam[k], limits);
    } catch (const Error& e) {
      throw e.withContext(fmt::format("projectMany: pose {}", k));
    }
  }
  const int w = camera.left.width, h = camera.left.height;
  const std::size_t per_batch =
      static_cast<std::size_t>(std::max(1, kAtlasMax / w)) * static_cast<std::size_t>(std::max(1, kAtlasMax / h));
  try {
    for (std::size_t b = 0; b < T_world_cam.size(); b += per_batch) {
      const std::size_t e = std::min(T_world_cam.size(), b + per_batch);
      runBatch(
          model, camera,
          {T_world_cam.begin() + static_cast<std::ptrdiff_t>(b), T_world_cam.begin() + static_cast<std::ptrdiff_t>(e)},
          limits, out.data() + b);
    }
  } catch (const vk::DeviceLost&) {
    lost = true;
    throw;
  }
}

// Views side by side, row by row, in the atlas: one submission.
void VulkanProjector::Impl::runBatch(const brep::BRep& model, const sensor::StereoCamera& camera,
                                     const std::vector<Eigen::Isometry3d>& T_world_cam,
                                     const sensor::SensorLimits& limits, scene::Projection* out) {
  const int w = camera.left.width, h = camera.left.height;
  const int n = static_cast<int>(T_world_cam.size());
  const int cols = std::min(n, std::max(1, kAtlasMax / w));
  const int rows = (n + cols - 1) / cols;
  const int area_w = cols * w, area_h = rows * h;
  ensureAtlas(area_w, area_h);
  uploadMesh(atlas, model, T_world_cam.size());
  atlas.runs.assign(1, {0u, atlas.index_count});
  std::vector<Eigen::Isometry3d> T_cam_world(T_world_cam.size());
  std::vector<Tile> tiles(T_world_cam.size());
  const Push base = basePush(camera, limits, model.faces().size());
  for (int t = 0; t < n; ++t) {
    T_cam_world[t] = T_world_cam[t].inverse();
    writeNormals(atlas, model, T_cam_world[t].linear(), static_cast<std::size_t>(t));
    tiles[t] = Tile{(t % cols) * w, (t / cols) * h, base};
    tiles[t].push.stereo[3] = static_cast<float>(tiles[t].x);
  }
  if (atlas.descriptors_stale) writeDescriptors(atlas);
  beginCommands();
  recordTiles(atlas, camera, T_cam_world, tiles, limits, area_w, area_h);
  submitForHost();
  for (int t = 0; t < n; ++t) readBackTile(atlas, limits, tiles[t].x, tiles[t].y, area_w, w, h, out[t]);
}

// Ends the recorded commands with the copies made visible to the host, submits and waits.
void VulkanProjector::Impl::submitForHost() {
  VkMemoryBarrier host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &host, 0, nullptr, 0,
                       nullptr);
  FACET_VK_CHECK(vkEndCommandBuffer(cmd));
  ctx.submitAndWait(cmd, fence);
}

void VulkanProjector::Impl::runOnDevice(std::span<const brep::BRep* const> models, const sensor::StereoCamera& camera,
                                        const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
                                        std::span<scene::Projection* const> out) {
  internal::checkArguments(camera, T_world_cam, limits);
  ensureImages(camera.left.width, camera.left.height);
  const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
  for (std::size_t m = 0; m < models.size(); ++m) upload(slots[m], *models[m], T_cam_world);
  beginCommands();
  triangles_drawn = 0;
  for (std::size_t m = 0; m < models.size(); ++m) record(slots[m], camera, T_cam_world, limits);
  submitForHost();
  if (models.size() == 2) {
    core::splitInTwo(worker.get(), [&](int half) {
      const auto m = static_cast<std::size_t>(half);
      readBack(slots[m], limits, *out[m]);
    });
    return;
  }
  for (std::size_t m = 0; m < models.size(); ++m) readBack(slots[m], limits, *out[m]);
}

VulkanProjector::VulkanProjector(const ProjectorOptions& options) : impl_(std::make_unique<Impl>(options)) {}
VulkanProjector::~VulkanProjector() = default;

void VulkanProjector::run(std::span<const brep::BRep* const> models, const sensor::StereoCamera& camera,
                          const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
                          std::span<scene::Projection* const> out) {
  impl_->run(models, camera, T_world_cam, limits, out);
}

void VulkanProjector::runMany(const brep::BRep& model, const sensor::StereoCamera& camera,
                              const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
                              std::vector<scene::Projection>& out) {
  impl_->runMany(model, camera, T_world_cam, limits, out);
}

std::string VulkanProjector::deviceName() const { return impl_->ctx.deviceName(); }

bool VulkanProjector::deviceLost() const { return impl_->lost; }

ProjectorStats VulkanProjector::stats() const {
  return {impl_->ctx.allocations(), impl_->ctx.submissions(), impl_->triangles_drawn};
}

std::vector<std::string> VulkanProjector::validationMessages() const { return impl_->ctx.validationMessages(); }

}  // namespace facet::gpu
