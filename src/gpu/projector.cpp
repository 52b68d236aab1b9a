// The Vulkan projector. Per model ("slot"): a raster pass from the left camera and one from the
// right camera draw face indices and metric depth; a compute pass applies the sensor limits and
// counts measurable pixels per face; a second compute pass applies the minimum-size rule. Both
// models go into one command buffer and one submission. Buffers and images are reused across calls
// and grow only when a model or the image outgrows them.
#include "facet/gpu/projector.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "facet/core/error.hpp"
#include "gpu/mesh.hpp"
#include "gpu/vk_context.hpp"
#include "shaders/limits_comp.h"
#include "shaders/raster_frag.h"
#include "shaders/raster_vert.h"

namespace facet::gpu {
namespace {

constexpr VkFormat kFaceFormat = VK_FORMAT_R32_UINT;
constexpr VkFormat kDepthLinearFormat = VK_FORMAT_R32_SFLOAT;
constexpr VkFormat kZBufferFormat = VK_FORMAT_D32_SFLOAT;
constexpr VkDeviceSize kMinBuffer = 256;

struct RasterPush {
  float T_cam_world[16];  // column-major
  float intrinsics[4];
  float viewport[4];
};

struct ComputePush {
  float intrinsics[4];
  float range[4];
  float stereo[4];
  std::int32_t size[4];
};

struct Target {
  vk::Image face;
  vk::Image depth;
  vk::Image zbuffer;
  VkFramebuffer framebuffer = VK_NULL_HANDLE;
};

struct Slot {
  Target left, right;
  vk::Buffer positions, vertex_face, indices, normals, ids, out_face, out_depth, out_flags, counts;
  VkDescriptorSet set = VK_NULL_HANDLE;
  std::uint32_t index_count = 0;
  std::size_t num_faces = 0;
  std::size_t degenerate_faces = 0;
};

}  // namespace

struct Projector::Impl {
  vk::Context ctx;
  VkRenderPass render_pass = VK_NULL_HANDLE;
  VkPipelineLayout raster_layout = VK_NULL_HANDLE;
  VkPipeline raster = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
  VkPipelineLayout compute_layout = VK_NULL_HANDLE;
  VkPipeline compute = VK_NULL_HANDLE;
  VkDescriptorPool pool = VK_NULL_HANDLE;
  VkCommandPool command_pool = VK_NULL_HANDLE;
  VkCommandBuffer cmd = VK_NULL_HANDLE;
  VkFence fence = VK_NULL_HANDLE;
  int width = 0;
  int height = 0;
  std::array<Slot, 2> slots;

  explicit Impl(const ProjectorOptions& options) : ctx(options.device_name, options.validation) {
    try {
      createPipelines();
      createCommands();
    } catch (...) {
      release();
      throw;
    }
  }
  ~Impl() { release(); }

  void release() {
    VkDevice d = ctx.device();
    if (d == VK_NULL_HANDLE) return;
    vkDeviceWaitIdle(d);
    for (Slot& s : slots) destroySlot(s);
    if (fence != VK_NULL_HANDLE) vkDestroyFence(d, fence, nullptr);
    if (command_pool != VK_NULL_HANDLE) vkDestroyCommandPool(d, command_pool, nullptr);
    if (pool != VK_NULL_HANDLE) vkDestroyDescriptorPool(d, pool, nullptr);
    if (compute != VK_NULL_HANDLE) vkDestroyPipeline(d, compute, nullptr);
    if (compute_layout != VK_NULL_HANDLE) vkDestroyPipelineLayout(d, compute_layout, nullptr);
    if (set_layout != VK_NULL_HANDLE) vkDestroyDescriptorSetLayout(d, set_layout, nullptr);
    if (raster != VK_NULL_HANDLE) vkDestroyPipeline(d, raster, nullptr);
    if (raster_layout != VK_NULL_HANDLE) vkDestroyPipelineLayout(d, raster_layout, nullptr);
    if (render_pass != VK_NULL_HANDLE) vkDestroyRenderPass(d, render_pass, nullptr);
    fence = VK_NULL_HANDLE;
    command_pool = VK_NULL_HANDLE;
    pool = VK_NULL_HANDLE;
    compute = raster = VK_NULL_HANDLE;
    compute_layout = raster_layout = VK_NULL_HANDLE;
    set_layout = VK_NULL_HANDLE;
    render_pass = VK_NULL_HANDLE;
  }

  void destroyTarget(Target& t) {
    if (t.framebuffer != VK_NULL_HANDLE) vkDestroyFramebuffer(ctx.device(), t.framebuffer, nullptr);
    t.framebuffer = VK_NULL_HANDLE;
    ctx.destroy(t.face);
    ctx.destroy(t.depth);
    ctx.destroy(t.zbuffer);
  }

  void destroySlot(Slot& s) {
    destroyTarget(s.left);
    destroyTarget(s.right);
    for (vk::Buffer* b : {&s.positions, &s.vertex_face, &s.indices, &s.normals, &s.ids, &s.out_face, &s.out_depth,
                          &s.out_flags, &s.counts}) {
      ctx.destroy(*b);
    }
  }

  void createPipelines() {
    VkDevice d = ctx.device();
    // Render pass: face index + metric depth colour targets, a z-buffer; colour ends in GENERAL so
    // the compute pass reads it as a storage image.
    std::array<VkAttachmentDescription, 3> att{};
    for (int i = 0; i < 3; ++i) {
      att[static_cast<std::size_t>(i)].samples = VK_SAMPLE_COUNT_1_BIT;
      att[static_cast<std::size_t>(i)].loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
      att[static_cast<std::size_t>(i)].storeOp = VK_ATTACHMENT_STORE_OP_STORE;
      att[static_cast<std::size_t>(i)].stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
      att[static_cast<std::size_t>(i)].stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
      att[static_cast<std::size_t>(i)].initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
      att[static_cast<std::size_t>(i)].finalLayout = VK_IMAGE_LAYOUT_GENERAL;
    }
    att[0].format = kFaceFormat;
    att[1].format = kDepthLinearFormat;
    att[2].format = kZBufferFormat;
    att[2].storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    att[2].finalLayout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL;
    std::array<VkAttachmentReference, 2> color_refs{
        VkAttachmentReference{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL},
        VkAttachmentReference{1, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL}};
    VkAttachmentReference depth_ref{2, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
    VkSubpassDescription sub{};
    sub.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    sub.colorAttachmentCount = 2;
    sub.pColorAttachments = color_refs.data();
    sub.pDepthStencilAttachment = &depth_ref;
    std::array<VkSubpassDependency, 2> deps{};
    deps[0].srcSubpass = VK_SUBPASS_EXTERNAL;
    deps[0].dstSubpass = 0;
    deps[0].srcStageMask = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT;
    deps[0].srcAccessMask = VK_ACCESS_SHADER_READ_BIT;
    deps[0].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT;
    deps[0].dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
    deps[1].srcSubpass = 0;
    deps[1].dstSubpass = VK_SUBPASS_EXTERNAL;
    deps[1].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    deps[1].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    deps[1].dstStageMask = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT;
    deps[1].dstAccessMask = VK_ACCESS_SHADER_READ_BIT;
    VkRenderPassCreateInfo rpi{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
    rpi.attachmentCount = static_cast<std::uint32_t>(att.size());
    rpi.pAttachments = att.data();
    rpi.subpassCount = 1;
    rpi.pSubpasses = &sub;
    rpi.dependencyCount = static_cast<std::uint32_t>(deps.size());
    rpi.pDependencies = deps.data();
    FACET_VK_CHECK(vkCreateRenderPass(d, &rpi, nullptr, &render_pass));

    VkPushConstantRange raster_push{VK_SHADER_STAGE_VERTEX_BIT, 0, sizeof(RasterPush)};
    VkPipelineLayoutCreateInfo pli{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    pli.pushConstantRangeCount = 1;
    pli.pPushConstantRanges = &raster_push;
    FACET_VK_CHECK(vkCreatePipelineLayout(d, &pli, nullptr, &raster_layout));

    VkShaderModule vert = ctx.createShader(facet_raster_vert, sizeof(facet_raster_vert));
    VkShaderModule frag = VK_NULL_HANDLE;
    VkShaderModule comp = VK_NULL_HANDLE;
    try {
      frag = ctx.createShader(facet_raster_frag, sizeof(facet_raster_frag));
      comp = ctx.createShader(facet_limits_comp, sizeof(facet_limits_comp));
      std::array<VkPipelineShaderStageCreateInfo, 2> stages{};
      stages[0] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_VERTEX_BIT, vert,
                   "main", nullptr};
      stages[1] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_FRAGMENT_BIT,
                   frag, "main", nullptr};
      std::array<VkVertexInputBindingDescription, 2> bindings{
          VkVertexInputBindingDescription{0, 3 * sizeof(float), VK_VERTEX_INPUT_RATE_VERTEX},
          VkVertexInputBindingDescription{1, sizeof(std::uint32_t), VK_VERTEX_INPUT_RATE_VERTEX}};
      std::array<VkVertexInputAttributeDescription, 2> attrs{
          VkVertexInputAttributeDescription{0, 0, VK_FORMAT_R32G32B32_SFLOAT, 0},
          VkVertexInputAttributeDescription{1, 1, VK_FORMAT_R32_UINT, 0}};
      VkPipelineVertexInputStateCreateInfo vin{VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
      vin.vertexBindingDescriptionCount = 2;
      vin.pVertexBindingDescriptions = bindings.data();
      vin.vertexAttributeDescriptionCount = 2;
      vin.pVertexAttributeDescriptions = attrs.data();
      VkPipelineInputAssemblyStateCreateInfo ia{VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
      ia.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
      VkPipelineViewportStateCreateInfo vp{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
      vp.viewportCount = 1;
      vp.scissorCount = 1;
      VkPipelineRasterizationStateCreateInfo rs{VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
      rs.polygonMode = VK_POLYGON_MODE_FILL;
      // Faces seen from behind are not measurable; with y down in the image a face turned to the
      // camera has positive framebuffer area, which Vulkan calls counter-clockwise.
      rs.cullMode = VK_CULL_MODE_BACK_BIT;
      rs.frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE;
      rs.lineWidth = 1.0f;
      VkPipelineMultisampleStateCreateInfo ms{VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
      ms.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
      VkPipelineDepthStencilStateCreateInfo ds{VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
      ds.depthTestEnable = VK_TRUE;
      ds.depthWriteEnable = VK_TRUE;
      ds.depthCompareOp = VK_COMPARE_OP_LESS;
      std::array<VkPipelineColorBlendAttachmentState, 2> blend{};
      for (auto& b : blend) b.colorWriteMask = VK_COLOR_COMPONENT_R_BIT;
      VkPipelineColorBlendStateCreateInfo cb{VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
      cb.attachmentCount = 2;
      cb.pAttachments = blend.data();
      std::array<VkDynamicState, 2> dyn{VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR};
      VkPipelineDynamicStateCreateInfo dy{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};
      dy.dynamicStateCount = 2;
      dy.pDynamicStates = dyn.data();
      VkGraphicsPipelineCreateInfo gpi{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
      gpi.stageCount = 2;
      gpi.pStages = stages.data();
      gpi.pVertexInputState = &vin;
      gpi.pInputAssemblyState = &ia;
      gpi.pViewportState = &vp;
      gpi.pRasterizationState = &rs;
      gpi.pMultisampleState = &ms;
      gpi.pDepthStencilState = &ds;
      gpi.pColorBlendState = &cb;
      gpi.pDynamicState = &dy;
      gpi.layout = raster_layout;
      gpi.renderPass = render_pass;
      FACET_VK_CHECK(vkCreateGraphicsPipelines(d, VK_NULL_HANDLE, 1, &gpi, nullptr, &raster));

      std::array<VkDescriptorSetLayoutBinding, 9> b{};
      for (std::uint32_t i = 0; i < 9; ++i) {
        b[i] = {i, i < 3 ? VK_DESCRIPTOR_TYPE_STORAGE_IMAGE : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1,
                VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
      }
      VkDescriptorSetLayoutCreateInfo dli{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
      dli.bindingCount = static_cast<std::uint32_t>(b.size());
      dli.pBindings = b.data();
      FACET_VK_CHECK(vkCreateDescriptorSetLayout(d, &dli, nullptr, &set_layout));
      VkPushConstantRange compute_push{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(ComputePush)};
      VkPipelineLayoutCreateInfo cli{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
      cli.setLayoutCount = 1;
      cli.pSetLayouts = &set_layout;
      cli.pushConstantRangeCount = 1;
      cli.pPushConstantRanges = &compute_push;
      FACET_VK_CHECK(vkCreatePipelineLayout(d, &cli, nullptr, &compute_layout));
      VkComputePipelineCreateInfo cpi{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
      cpi.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_COMPUTE_BIT, comp,
                   "main", nullptr};
      cpi.layout = compute_layout;
      FACET_VK_CHECK(vkCreateComputePipelines(d, VK_NULL_HANDLE, 1, &cpi, nullptr, &compute));
    } catch (...) {
      vkDestroyShaderModule(d, vert, nullptr);
      if (frag != VK_NULL_HANDLE) vkDestroyShaderModule(d, frag, nullptr);
      if (comp != VK_NULL_HANDLE) vkDestroyShaderModule(d, comp, nullptr);
      throw;
    }
    vkDestroyShaderModule(d, vert, nullptr);
    vkDestroyShaderModule(d, frag, nullptr);
    vkDestroyShaderModule(d, comp, nullptr);

    std::array<VkDescriptorPoolSize, 2> sizes{VkDescriptorPoolSize{VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 6},
                                              VkDescriptorPoolSize{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 12}};
    VkDescriptorPoolCreateInfo dpi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    dpi.maxSets = 2;
    dpi.poolSizeCount = 2;
    dpi.pPoolSizes = sizes.data();
    FACET_VK_CHECK(vkCreateDescriptorPool(d, &dpi, nullptr, &pool));
    std::array<VkDescriptorSetLayout, 2> layouts{set_layout, set_layout};
    VkDescriptorSetAllocateInfo dai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    dai.descriptorPool = pool;
    dai.descriptorSetCount = 2;
    dai.pSetLayouts = layouts.data();
    std::array<VkDescriptorSet, 2> sets{};
    FACET_VK_CHECK(vkAllocateDescriptorSets(d, &dai, sets.data()));
    slots[0].set = sets[0];
    slots[1].set = sets[1];
  }

  void createCommands() {
    VkCommandPoolCreateInfo cpi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    cpi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    cpi.queueFamilyIndex = ctx.queueFamily();
    FACET_VK_CHECK(vkCreateCommandPool(ctx.device(), &cpi, nullptr, &command_pool));
    VkCommandBufferAllocateInfo cai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    cai.commandPool = command_pool;
    cai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    cai.commandBufferCount = 1;
    FACET_VK_CHECK(vkAllocateCommandBuffers(ctx.device(), &cai, &cmd));
    VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    FACET_VK_CHECK(vkCreateFence(ctx.device(), &fi, nullptr, &fence));
  }

  void createTarget(Target& t) {
    const auto w = static_cast<std::uint32_t>(width), h = static_cast<std::uint32_t>(height);
    const VkImageUsageFlags color = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_STORAGE_BIT;
    t.face = ctx.createImage(w, h, kFaceFormat, color, VK_IMAGE_ASPECT_COLOR_BIT);
    t.depth = ctx.createImage(w, h, kDepthLinearFormat, color, VK_IMAGE_ASPECT_COLOR_BIT);
    t.zbuffer = ctx.createImage(w, h, kZBufferFormat, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT,
                                VK_IMAGE_ASPECT_DEPTH_BIT);
    std::array<VkImageView, 3> views{t.face.view, t.depth.view, t.zbuffer.view};
    VkFramebufferCreateInfo fi{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
    fi.renderPass = render_pass;
    fi.attachmentCount = 3;
    fi.pAttachments = views.data();
    fi.width = w;
    fi.height = h;
    fi.layers = 1;
    FACET_VK_CHECK(vkCreateFramebuffer(ctx.device(), &fi, nullptr, &t.framebuffer));
  }

  // Images sized to the camera; recreated only when the camera size changes. The colour images
  // start in GENERAL so a compute pass may read a target that no raster pass wrote this time.
  void ensureImages(int w, int h) {
    if (w == width && h == height) return;
    vkDeviceWaitIdle(ctx.device());
    for (Slot& s : slots) {
      destroyTarget(s.left);
      destroyTarget(s.right);
    }
    width = w;
    height = h;
    try {
      createImagesAndOutputs();
    } catch (...) {
      width = height = 0;  // the next call starts over
      throw;
    }
  }

  void createImagesAndOutputs() {
    for (Slot& s : slots) {
      createTarget(s.left);
      createTarget(s.right);
    }
    beginCommands();
    std::vector<VkImageMemoryBarrier> barriers;
    for (Slot& s : slots) {
      for (Target* t : {&s.left, &s.right}) {
        for (vk::Image* img : {&t->face, &t->depth}) {
          VkImageMemoryBarrier b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
          b.srcAccessMask = 0;
          b.dstAccessMask = VK_ACCESS_SHADER_READ_BIT;
          b.oldLayout = VK_IMAGE_LAYOUT_UNDEFINED;
          b.newLayout = VK_IMAGE_LAYOUT_GENERAL;
          b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
          b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
          b.image = img->image;
          b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
          barriers.push_back(b);
        }
      }
    }
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr,
                         0, nullptr, static_cast<std::uint32_t>(barriers.size()), barriers.data());
    FACET_VK_CHECK(vkEndCommandBuffer(cmd));
    ctx.submitAndWait(cmd, fence);
    for (Slot& s : slots) {
      const VkDeviceSize pixels = static_cast<VkDeviceSize>(width) * static_cast<VkDeviceSize>(height) * 4;
      for (vk::Buffer* b : {&s.out_face, &s.out_depth, &s.out_flags}) {
        ctx.destroy(*b);
        *b = ctx.createHostBuffer(pixels, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
      }
    }
  }

  // Grows a buffer to hold `bytes`, doubling so a slowly growing model does not reallocate each view.
  bool ensureBuffer(vk::Buffer& b, VkDeviceSize bytes, VkBufferUsageFlags usage) {
    bytes = std::max(bytes, kMinBuffer);
    if (b.buffer != VK_NULL_HANDLE && b.size >= bytes) return false;
    const VkDeviceSize size = std::max(bytes, 2 * b.size);
    ctx.destroy(b);
    b = ctx.createHostBuffer(size, usage);
    return true;
  }

  void upload(Slot& s, const brep::BRep& model, const Eigen::Isometry3d& T_cam_world) {
    const internal::ProjectionMesh mesh = internal::buildMesh(model);
    const VkBufferUsageFlags vertex = VK_BUFFER_USAGE_VERTEX_BUFFER_BIT;
    const VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
    ensureBuffer(s.positions, mesh.positions.size() * sizeof(float), vertex);
    ensureBuffer(s.vertex_face, mesh.vertex_face.size() * sizeof(std::uint32_t), vertex);
    ensureBuffer(s.indices, mesh.indices.size() * sizeof(std::uint32_t), VK_BUFFER_USAGE_INDEX_BUFFER_BIT);
    const std::size_t nf = model.faces().size();
    ensureBuffer(s.normals, nf * 4 * sizeof(float), storage);
    ensureBuffer(s.ids, nf * sizeof(std::uint32_t), storage);
    ensureBuffer(s.counts, nf * sizeof(std::uint32_t), storage | VK_BUFFER_USAGE_TRANSFER_DST_BIT);
    std::memcpy(s.positions.mapped, mesh.positions.data(), mesh.positions.size() * sizeof(float));
    std::memcpy(s.vertex_face.mapped, mesh.vertex_face.data(), mesh.vertex_face.size() * sizeof(std::uint32_t));
    std::memcpy(s.indices.mapped, mesh.indices.data(), mesh.indices.size() * sizeof(std::uint32_t));
    auto* normals = static_cast<float*>(s.normals.mapped);
    auto* ids = static_cast<std::uint32_t*>(s.ids.mapped);
    const Eigen::Matrix3d R = T_cam_world.linear();
    for (std::size_t f = 0; f < nf; ++f) {
      const Eigen::Vector3f n = (R * model.faces()[f].plane.normal).cast<float>();
      normals[4 * f] = n.x();
      normals[4 * f + 1] = n.y();
      normals[4 * f + 2] = n.z();
      normals[4 * f + 3] = 0.0f;
      ids[f] = model.faces()[f].id;
    }
    s.index_count = static_cast<std::uint32_t>(mesh.indices.size());
    s.num_faces = nf;
    s.degenerate_faces = mesh.degenerate_faces;
    writeDescriptors(s);
  }

  void writeDescriptors(Slot& s) {
    std::array<VkDescriptorImageInfo, 3> images{
        VkDescriptorImageInfo{VK_NULL_HANDLE, s.left.face.view, VK_IMAGE_LAYOUT_GENERAL},
        VkDescriptorImageInfo{VK_NULL_HANDLE, s.left.depth.view, VK_IMAGE_LAYOUT_GENERAL},
        VkDescriptorImageInfo{VK_NULL_HANDLE, s.right.depth.view, VK_IMAGE_LAYOUT_GENERAL}};
    std::array<const vk::Buffer*, 6> buffers{&s.normals, &s.ids, &s.out_face, &s.out_depth, &s.out_flags, &s.counts};
    std::array<VkDescriptorBufferInfo, 6> infos{};
    std::array<VkWriteDescriptorSet, 9> writes{};
    for (std::uint32_t i = 0; i < 9; ++i) {
      writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
      writes[i].dstSet = s.set;
      writes[i].dstBinding = i;
      writes[i].descriptorCount = 1;
      if (i < 3) {
        writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
        writes[i].pImageInfo = &images[i];
      } else {
        infos[i - 3] = {buffers[i - 3]->buffer, 0, VK_WHOLE_SIZE};
        writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        writes[i].pBufferInfo = &infos[i - 3];
      }
    }
    vkUpdateDescriptorSets(ctx.device(), static_cast<std::uint32_t>(writes.size()), writes.data(), 0, nullptr);
  }

  void beginCommands() {
    FACET_VK_CHECK(vkResetCommandBuffer(cmd, 0));
    VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    FACET_VK_CHECK(vkBeginCommandBuffer(cmd, &bi));
  }

  void drawPass(const Slot& s, const Target& t, const sensor::PinholeCamera& cam, const Eigen::Isometry3d& T_cam_world) {
    std::array<VkClearValue, 3> clears{};
    clears[0].color.uint32[0] = brep::kNoFace;
    clears[1].color.float32[0] = std::numeric_limits<float>::infinity();
    clears[2].depthStencil = {1.0f, 0};
    VkRenderPassBeginInfo rbi{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
    rbi.renderPass = render_pass;
    rbi.framebuffer = t.framebuffer;
    rbi.renderArea = {{0, 0}, {static_cast<std::uint32_t>(width), static_cast<std::uint32_t>(height)}};
    rbi.clearValueCount = 3;
    rbi.pClearValues = clears.data();
    vkCmdBeginRenderPass(cmd, &rbi, VK_SUBPASS_CONTENTS_INLINE);
    if (s.index_count > 0) {
      vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, raster);
      VkViewport vp{0, 0, static_cast<float>(width), static_cast<float>(height), 0.0f, 1.0f};
      VkRect2D sc{{0, 0}, {static_cast<std::uint32_t>(width), static_cast<std::uint32_t>(height)}};
      vkCmdSetViewport(cmd, 0, 1, &vp);
      vkCmdSetScissor(cmd, 0, 1, &sc);
      RasterPush push{};
      const Eigen::Matrix4f m = T_cam_world.matrix().cast<float>();
      std::memcpy(push.T_cam_world, m.data(), sizeof(push.T_cam_world));
      push.intrinsics[0] = static_cast<float>(cam.fx);
      push.intrinsics[1] = static_cast<float>(cam.fy);
      push.intrinsics[2] = static_cast<float>(cam.cx);
      push.intrinsics[3] = static_cast<float>(cam.cy);
      push.viewport[0] = static_cast<float>(width);
      push.viewport[1] = static_cast<float>(height);
      push.viewport[2] = static_cast<float>(internal::kNear_m);
      push.viewport[3] = static_cast<float>(internal::kFar_m);
      vkCmdPushConstants(cmd, raster_layout, VK_SHADER_STAGE_VERTEX_BIT, 0, sizeof(push), &push);
      std::array<VkBuffer, 2> vbufs{s.positions.buffer, s.vertex_face.buffer};
      std::array<VkDeviceSize, 2> offsets{0, 0};
      vkCmdBindVertexBuffers(cmd, 0, 2, vbufs.data(), offsets.data());
      vkCmdBindIndexBuffer(cmd, s.indices.buffer, 0, VK_INDEX_TYPE_UINT32);
      vkCmdDrawIndexed(cmd, s.index_count, 1, 0, 0, 0);
    }
    vkCmdEndRenderPass(cmd);
  }

  void record(Slot& s, const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_cam_world,
              const sensor::SensorLimits& limits) {
    vkCmdFillBuffer(cmd, s.counts.buffer, 0, VK_WHOLE_SIZE, 0);
    drawPass(s, s.left, camera.left, T_cam_world);
    if (limits.stereo_check) drawPass(s, s.right, camera.left, camera.T_left_right().inverse() * T_cam_world);
    VkMemoryBarrier fill{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    fill.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    fill.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &fill, 0,
                         nullptr, 0, nullptr);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, compute);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, compute_layout, 0, 1, &s.set, 0, nullptr);
    const sensor::PinholeCamera& cam = camera.left;
    ComputePush push{};
    push.intrinsics[0] = static_cast<float>(cam.fx);
    push.intrinsics[1] = static_cast<float>(cam.fy);
    push.intrinsics[2] = static_cast<float>(cam.cx);
    push.intrinsics[3] = static_cast<float>(cam.cy);
    push.range[0] = static_cast<float>(limits.range_min_m);
    push.range[1] = static_cast<float>(limits.range_max_m);
    push.range[2] = static_cast<float>(std::cos(limits.incidence_max_rad));
    push.range[3] = static_cast<float>(camera.baseline_m);
    push.stereo[0] = static_cast<float>(limits.stereo_depth_tol_m);
    push.stereo[1] = limits.stereo_check ? 1.0f : 0.0f;
    push.stereo[2] = static_cast<float>(limits.min_face_pixels);
    push.stereo[3] = 0.0f;
    push.size[0] = width;
    push.size[1] = height;
    const auto gx = static_cast<std::uint32_t>((width + 15) / 16);
    const auto gy = static_cast<std::uint32_t>((height + 15) / 16);
    vkCmdPushConstants(cmd, compute_layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(push), &push);
    vkCmdDispatch(cmd, gx, gy, 1);
    VkMemoryBarrier between{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    between.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    between.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1,
                         &between, 0, nullptr, 0, nullptr);
    push.stereo[3] = 1.0f;
    vkCmdPushConstants(cmd, compute_layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(push), &push);
    vkCmdDispatch(cmd, gx, gy, 1);
  }

  Projection readBack(const Slot& s) const {
    Projection p;
    p.width = width;
    p.height = height;
    const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    p.face_id.resize(n);
    p.depth_m.resize(n);
    p.flags.resize(n);
    std::memcpy(p.face_id.data(), s.out_face.mapped, n * sizeof(std::uint32_t));
    std::memcpy(p.depth_m.data(), s.out_depth.mapped, n * sizeof(float));
    const auto* flags = static_cast<const std::uint32_t*>(s.out_flags.mapped);
    for (std::size_t k = 0; k < n; ++k) p.flags[k] = static_cast<std::uint8_t>(flags[k]);
    p.face_pixels.resize(s.num_faces);
    std::memcpy(p.face_pixels.data(), s.counts.mapped, s.num_faces * sizeof(std::uint32_t));
    p.degenerate_faces = s.degenerate_faces;
    return p;
  }

  std::vector<Projection> run(const std::vector<const brep::BRep*>& models, const sensor::StereoCamera& camera,
                              const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits) {
    internal::checkArguments(camera, T_world_cam, limits);
    ensureImages(camera.left.width, camera.left.height);
    const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
    for (std::size_t m = 0; m < models.size(); ++m) upload(slots[m], *models[m], T_cam_world);
    beginCommands();
    for (std::size_t m = 0; m < models.size(); ++m) record(slots[m], camera, T_cam_world, limits);
    VkMemoryBarrier host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    host.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &host, 0,
                         nullptr, 0, nullptr);
    FACET_VK_CHECK(vkEndCommandBuffer(cmd));
    ctx.submitAndWait(cmd, fence);
    std::vector<Projection> out;
    for (std::size_t m = 0; m < models.size(); ++m) out.push_back(readBack(slots[m]));
    return out;
  }
};

Projector::Projector(const ProjectorOptions& options) : impl_(std::make_unique<Impl>(options)) {}
Projector::~Projector() = default;
Projector::Projector(Projector&&) noexcept = default;
Projector& Projector::operator=(Projector&&) noexcept = default;

Projection Projector::project(const brep::BRep& brep, const sensor::StereoCamera& camera,
                              const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits) {
  return std::move(impl_->run({&brep}, camera, T_world_cam, limits).front());
}

std::pair<Projection, Projection> Projector::projectPair(const brep::BRep& world, const brep::BRep& current,
                                                         const sensor::StereoCamera& camera,
                                                         const Eigen::Isometry3d& T_world_cam,
                                                         const sensor::SensorLimits& limits) {
  auto out = impl_->run({&world, &current}, camera, T_world_cam, limits);
  return {std::move(out[0]), std::move(out[1])};
}

std::string Projector::deviceName() const { return impl_->ctx.deviceName(); }

ProjectorStats Projector::stats() const { return {impl_->ctx.allocations(), impl_->ctx.submissions()}; }

std::vector<std::string> Projector::validationMessages() const { return impl_->ctx.validationMessages(); }

}  // namespace facet::gpu
