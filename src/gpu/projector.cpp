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
#include "core/worker.hpp"
#include "gpu/mesh.hpp"
#include "gpu/vk_context.hpp"
#include "shaders/limits_frag.h"
#include "shaders/raster_vert.h"

namespace facet::gpu {
namespace {

constexpr VkFormat kPackedFormat = VK_FORMAT_R32_UINT;
constexpr VkFormat kZBufferFormat = VK_FORMAT_D32_SFLOAT;
constexpr VkDeviceSize kMinBuffer = 256;
constexpr std::uint32_t kFaceBits = 27;  // face index bits of a packed pixel; flags above
constexpr std::uint32_t kFaceMask = (1u << kFaceBits) - 1u;
// The atlas of projectMany stays within 4096 x 4096 pixels, the size every Vulkan device supports
// for a framebuffer and a 2D image; more views than fit go into further submissions.
constexpr int kAtlasMax = 4096;

struct Push {  // shared by raster.vert and limits.frag (128 bytes, the guaranteed minimum)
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
  std::vector<brep::FaceId> ids;  // face index -> ID
  std::vector<internal::ProjectionMesh::FaceRange> faces;  // the mesh's faces: index runs and spheres
  // What a view draws: (first index, count) runs of the faces inside the view (all of them in an atlas).
  std::vector<std::pair<std::uint32_t, std::uint32_t>> runs;
};

VkAttachmentDescription attachment(VkFormat format, VkAttachmentStoreOp store, VkImageLayout final_layout) {
  VkAttachmentDescription a{};
  a.format = format;
  a.samples = VK_SAMPLE_COUNT_1_BIT;
  a.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
  a.storeOp = store;
  a.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
  a.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
  a.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  a.finalLayout = final_layout;
  return a;
}

}  // namespace

struct VulkanProjector::Impl {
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

  explicit Impl(const ProjectorOptions& options) : ctx(options.device_name, options.validation) {
    try {
      createPasses();
      createPipelines();
      createDescriptors();
      createCommands();
    } catch (...) {
      release();
      throw;
    }
  }
  ~Impl() { release(); }

  template <typename T, typename F>
  void destroyHandle(T& handle, F destroy) {
    if (handle != VK_NULL_HANDLE) destroy(ctx.device(), handle, nullptr);
    handle = VK_NULL_HANDLE;
  }

  void release() {
    if (ctx.device() == VK_NULL_HANDLE) return;
    vkDeviceWaitIdle(ctx.device());
    for (Slot* s : {&slots[0], &slots[1], &atlas}) {
      destroyImages(*s);
      for (vk::Buffer* b : {&s->positions, &s->vertex_face, &s->indices, &s->normals, &s->out_packed, &s->out_depth}) {
        ctx.destroy(*b);
      }
    }
    destroyHandle(fence, vkDestroyFence);
    destroyHandle(command_pool, vkDestroyCommandPool);
    destroyHandle(pool, vkDestroyDescriptorPool);
    destroyHandle(sampler, vkDestroySampler);
    destroyHandle(left_pipeline, vkDestroyPipeline);
    destroyHandle(right_pipeline, vkDestroyPipeline);
    destroyHandle(layout, vkDestroyPipelineLayout);
    destroyHandle(set_layout, vkDestroyDescriptorSetLayout);
    destroyHandle(left_pass, vkDestroyRenderPass);
    destroyHandle(right_pass, vkDestroyRenderPass);
  }

  void destroyImages(Slot& s) {
    destroyHandle(s.left_fb, vkDestroyFramebuffer);
    destroyHandle(s.right_fb, vkDestroyFramebuffer);
    for (vk::Image* i : {&s.packed, &s.zbuffer, &s.right_zbuffer}) ctx.destroy(*i);
  }

  void createPasses() {
    // Left: packed face | flags, and the z-buffer, both read back by copies (metric depth is
    // recovered from the z-buffer on the CPU: one colour target less to clear and write).
    std::array<VkAttachmentDescription, 2> left{
        attachment(kPackedFormat, VK_ATTACHMENT_STORE_OP_STORE, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL),
        attachment(kZBufferFormat, VK_ATTACHMENT_STORE_OP_STORE, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL)};
    VkAttachmentReference color_ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkAttachmentReference left_depth{1, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
    VkSubpassDescription left_sub{};
    left_sub.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    left_sub.colorAttachmentCount = 1;
    left_sub.pColorAttachments = &color_ref;
    left_sub.pDepthStencilAttachment = &left_depth;
    std::array<VkSubpassDependency, 2> left_deps{};
    // The right z-buffer written by the previous pass is read by this pass's fragment shader.
    left_deps[0] = {VK_SUBPASS_EXTERNAL, 0, VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                    VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
                    VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT,
                    VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT, 0};
    left_deps[1] = {0, VK_SUBPASS_EXTERNAL,
                    VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT,
                    VK_PIPELINE_STAGE_TRANSFER_BIT,
                    VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
                    VK_ACCESS_TRANSFER_READ_BIT, 0};
    VkRenderPassCreateInfo rpi{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
    rpi.attachmentCount = static_cast<std::uint32_t>(left.size());
    rpi.pAttachments = left.data();
    rpi.subpassCount = 1;
    rpi.pSubpasses = &left_sub;
    rpi.dependencyCount = static_cast<std::uint32_t>(left_deps.size());
    rpi.pDependencies = left_deps.data();
    FACET_VK_CHECK(vkCreateRenderPass(ctx.device(), &rpi, nullptr, &left_pass));

    // Right: depth only, then sampled by the left pass.
    VkAttachmentDescription right = attachment(kZBufferFormat, VK_ATTACHMENT_STORE_OP_STORE,
                                               VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
    VkAttachmentReference right_depth{0, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
    VkSubpassDescription right_sub{};
    right_sub.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    right_sub.pDepthStencilAttachment = &right_depth;
    std::array<VkSubpassDependency, 2> right_deps{};
    right_deps[0] = {VK_SUBPASS_EXTERNAL, 0, VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT,
                     VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT,
                     VK_ACCESS_SHADER_READ_BIT, VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT, 0};
    right_deps[1] = {0, VK_SUBPASS_EXTERNAL, VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT,
                     VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT, VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
                     VK_ACCESS_SHADER_READ_BIT, 0};
    rpi.attachmentCount = 1;
    rpi.pAttachments = &right;
    rpi.pSubpasses = &right_sub;
    rpi.dependencyCount = static_cast<std::uint32_t>(right_deps.size());
    rpi.pDependencies = right_deps.data();
    FACET_VK_CHECK(vkCreateRenderPass(ctx.device(), &rpi, nullptr, &right_pass));
  }

  void createPipelines() {
    VkDevice d = ctx.device();
    std::array<VkDescriptorSetLayoutBinding, 2> b{
        VkDescriptorSetLayoutBinding{0, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_FRAGMENT_BIT, nullptr},
        VkDescriptorSetLayoutBinding{1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_VERTEX_BIT, nullptr}};
    VkDescriptorSetLayoutCreateInfo dli{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    dli.bindingCount = static_cast<std::uint32_t>(b.size());
    dli.pBindings = b.data();
    FACET_VK_CHECK(vkCreateDescriptorSetLayout(d, &dli, nullptr, &set_layout));
    VkPushConstantRange push{VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(Push)};
    VkPipelineLayoutCreateInfo pli{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    pli.setLayoutCount = 1;
    pli.pSetLayouts = &set_layout;
    pli.pushConstantRangeCount = 1;
    pli.pPushConstantRanges = &push;
    FACET_VK_CHECK(vkCreatePipelineLayout(d, &pli, nullptr, &layout));

    VkShaderModule vert = ctx.createShader(facet_raster_vert, sizeof(facet_raster_vert));
    VkShaderModule frag = VK_NULL_HANDLE;
    try {
      frag = ctx.createShader(facet_limits_frag, sizeof(facet_limits_frag));
      left_pipeline = createPipeline(vert, frag, left_pass, 1);
      right_pipeline = createPipeline(vert, VK_NULL_HANDLE, right_pass, 0);
    } catch (...) {
      vkDestroyShaderModule(d, vert, nullptr);
      if (frag != VK_NULL_HANDLE) vkDestroyShaderModule(d, frag, nullptr);
      throw;
    }
    vkDestroyShaderModule(d, vert, nullptr);
    vkDestroyShaderModule(d, frag, nullptr);
  }

  VkPipeline createPipeline(VkShaderModule vert, VkShaderModule frag, VkRenderPass pass, std::uint32_t colors) {
    std::array<VkPipelineShaderStageCreateInfo, 2> stages{};
    stages[0] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_VERTEX_BIT, vert,
                 "main", nullptr};
    stages[1] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_FRAGMENT_BIT, frag,
                 "main", nullptr};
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
    for (auto& a : blend) a.colorWriteMask = VK_COLOR_COMPONENT_R_BIT;
    VkPipelineColorBlendStateCreateInfo cb{VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
    cb.attachmentCount = colors;
    cb.pAttachments = blend.data();
    std::array<VkDynamicState, 2> dyn{VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR};
    VkPipelineDynamicStateCreateInfo dy{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};
    dy.dynamicStateCount = 2;
    dy.pDynamicStates = dyn.data();
    VkGraphicsPipelineCreateInfo gpi{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
    gpi.stageCount = frag != VK_NULL_HANDLE ? 2 : 1;
    gpi.pStages = stages.data();
    gpi.pVertexInputState = &vin;
    gpi.pInputAssemblyState = &ia;
    gpi.pViewportState = &vp;
    gpi.pRasterizationState = &rs;
    gpi.pMultisampleState = &ms;
    gpi.pDepthStencilState = &ds;
    gpi.pColorBlendState = &cb;
    gpi.pDynamicState = &dy;
    gpi.layout = layout;
    gpi.renderPass = pass;
    VkPipeline pipeline = VK_NULL_HANDLE;
    FACET_VK_CHECK(vkCreateGraphicsPipelines(ctx.device(), VK_NULL_HANDLE, 1, &gpi, nullptr, &pipeline));
    return pipeline;
  }

  void createDescriptors() {
    VkSamplerCreateInfo si{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
    si.magFilter = VK_FILTER_NEAREST;
    si.minFilter = VK_FILTER_NEAREST;
    si.addressModeU = si.addressModeV = si.addressModeW = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
    FACET_VK_CHECK(vkCreateSampler(ctx.device(), &si, nullptr, &sampler));
    std::array<VkDescriptorPoolSize, 2> sizes{VkDescriptorPoolSize{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 3},
                                              VkDescriptorPoolSize{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 3}};
    VkDescriptorPoolCreateInfo dpi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    dpi.maxSets = 3;
    dpi.poolSizeCount = 2;
    dpi.pPoolSizes = sizes.data();
    FACET_VK_CHECK(vkCreateDescriptorPool(ctx.device(), &dpi, nullptr, &pool));
    std::array<VkDescriptorSetLayout, 3> layouts{set_layout, set_layout, set_layout};
    VkDescriptorSetAllocateInfo dai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    dai.descriptorPool = pool;
    dai.descriptorSetCount = 3;
    dai.pSetLayouts = layouts.data();
    std::array<VkDescriptorSet, 3> sets{};
    FACET_VK_CHECK(vkAllocateDescriptorSets(ctx.device(), &dai, sets.data()));
    slots[0].set = sets[0];
    slots[1].set = sets[1];
    atlas.set = sets[2];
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

  VkFramebuffer framebuffer(VkRenderPass pass, std::initializer_list<VkImageView> views, int w, int h) {
    VkFramebufferCreateInfo fi{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
    fi.renderPass = pass;
    fi.attachmentCount = static_cast<std::uint32_t>(views.size());
    fi.pAttachments = views.begin();
    fi.width = static_cast<std::uint32_t>(w);
    fi.height = static_cast<std::uint32_t>(h);
    fi.layers = 1;
    VkFramebuffer fb = VK_NULL_HANDLE;
    FACET_VK_CHECK(vkCreateFramebuffer(ctx.device(), &fi, nullptr, &fb));
    return fb;
  }

  // Images sized to the camera; recreated only when the camera size changes.
  void ensureImages(int w, int h) {
    if (w == width && h == height) return;
    FACET_VK_CHECK(vkDeviceWaitIdle(ctx.device()));
    for (Slot& s : slots) destroyImages(s);
    width = w;
    height = h;
    try {
      createImages();
    } catch (...) {
      width = height = 0;  // the next call starts over
      throw;
    }
  }

  void createImages() {
    for (Slot& s : slots) createSlotImages(s, width, height);
    prepareRightZBuffers({&slots[0], &slots[1]});
  }

  void createSlotImages(Slot& s, int width_px, int height_px) {
    const auto w = static_cast<std::uint32_t>(width_px), h = static_cast<std::uint32_t>(height_px);
    const VkImageUsageFlags color = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
    s.packed = ctx.createImage(w, h, kPackedFormat, color, VK_IMAGE_ASPECT_COLOR_BIT);
    s.zbuffer = ctx.createImage(w, h, kZBufferFormat,
                                VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                                VK_IMAGE_ASPECT_DEPTH_BIT);
    s.right_zbuffer = ctx.createImage(w, h, kZBufferFormat,
                                      VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT,
                                      VK_IMAGE_ASPECT_DEPTH_BIT);
    s.left_fb = framebuffer(left_pass, {s.packed.view, s.zbuffer.view}, width_px, height_px);
    s.right_fb = framebuffer(right_pass, {s.right_zbuffer.view}, width_px, height_px);
    const VkDeviceSize bytes = static_cast<VkDeviceSize>(w) * h * 4;
    ctx.destroy(s.out_packed);
    ctx.destroy(s.out_depth);
    s.out_packed = ctx.createHostBuffer(bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT);
    s.out_depth = ctx.createHostBuffer(bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT);
  }

  // The right z-buffer is sampled even when the stereo check is off and no pass wrote it: give it
  // the layout the descriptor names, then write the slots' descriptors.
  void prepareRightZBuffers(std::initializer_list<Slot*> fresh) {
    beginCommands();
    std::vector<VkImageMemoryBarrier> barriers;
    for (Slot* s : fresh) {
      VkImageMemoryBarrier b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
      b.dstAccessMask = VK_ACCESS_SHADER_READ_BIT;
      b.oldLayout = VK_IMAGE_LAYOUT_UNDEFINED;
      b.newLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
      b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
      b.image = s->right_zbuffer.image;
      b.subresourceRange = {VK_IMAGE_ASPECT_DEPTH_BIT, 0, 1, 0, 1};
      barriers.push_back(b);
    }
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT, 0, 0, nullptr,
                         0, nullptr, static_cast<std::uint32_t>(barriers.size()), barriers.data());
    FACET_VK_CHECK(vkEndCommandBuffer(cmd));
    ctx.submitAndWait(cmd, fence);
    for (Slot* s : fresh) writeDescriptors(*s);
  }

  // The atlas grows to hold w x h pixels and never shrinks (a planner asks for the same batch each view).
  void ensureAtlas(int w, int h) {
    if (w <= atlas_w && h <= atlas_h) return;
    FACET_VK_CHECK(vkDeviceWaitIdle(ctx.device()));
    destroyImages(atlas);
    const int nw = std::max(w, atlas_w), nh = std::max(h, atlas_h);
    atlas_w = atlas_h = 0;  // until the images exist
    createSlotImages(atlas, nw, nh);
    atlas_w = nw;
    atlas_h = nh;
    prepareRightZBuffers({&atlas});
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
    uploadMesh(s, model, 1);
    writeNormals(s, model, T_cam_world.linear(), 0);
    if (s.descriptors_stale) writeDescriptors(s);
  }

  // The model's triangles (kept while the same B-Rep comes again) and room for `views` blocks of
  // camera-frame normals.
  void uploadMesh(Slot& s, const brep::BRep& model, std::size_t views) {
    const std::size_t nf = model.faces().size();
    if (nf > kFaceMask) throw Error(fmt::format("projector: {} faces exceed the limit of {}", nf, kFaceMask));
    // A failure below (an allocation, say) must leave nothing stale for the next call: the descriptors
    // are rewritten once a buffer was replaced, and the mesh is uploaded again unless it completed.
    if (ensureBuffer(s.normals, views * nf * 4 * sizeof(float), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT)) {
      s.descriptors_stale = true;
    }
    if (s.mesh_revision != model.revision() || model.revision() == 0) {
      s.mesh_revision = 0;
      internal::buildMesh(model, mesh, mesh_scratch);
      ensureBuffer(s.positions, mesh.positions.size() * sizeof(float), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
      ensureBuffer(s.vertex_face, mesh.vertex_face.size() * sizeof(std::uint32_t), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
      ensureBuffer(s.indices, mesh.indices.size() * sizeof(std::uint32_t), VK_BUFFER_USAGE_INDEX_BUFFER_BIT);
      if (!mesh.indices.empty()) {  // an empty model has nothing to copy (and null data pointers)
        std::memcpy(s.positions.mapped, mesh.positions.data(), mesh.positions.size() * sizeof(float));
        std::memcpy(s.vertex_face.mapped, mesh.vertex_face.data(), mesh.vertex_face.size() * sizeof(std::uint32_t));
        std::memcpy(s.indices.mapped, mesh.indices.data(), mesh.indices.size() * sizeof(std::uint32_t));
      }
      s.index_count = static_cast<std::uint32_t>(mesh.indices.size());
      s.faces.assign(mesh.faces.begin(), mesh.faces.end());
      s.degenerate_faces = mesh.degenerate_faces;
      s.mesh_revision = model.revision();
      s.ids.resize(nf);
      for (std::size_t f = 0; f < nf; ++f) s.ids[f] = model.faces()[f].id;
    }
  }

  // Block `view` of the normals: the faces' normals rotated into that view's camera frame.
  void writeNormals(Slot& s, const brep::BRep& model, const Eigen::Matrix3d& R_cam_world, std::size_t view) {
    const std::size_t nf = model.faces().size();
    auto* normals = static_cast<float*>(s.normals.mapped) + 4 * nf * view;
    for (std::size_t f = 0; f < nf; ++f) {
      const Eigen::Vector3f n = (R_cam_world * model.faces()[f].plane.normal).cast<float>();
      normals[4 * f] = n.x();
      normals[4 * f + 1] = n.y();
      normals[4 * f + 2] = n.z();
      normals[4 * f + 3] = 0.0f;
    }
  }

  void writeDescriptors(Slot& s) {
    if (s.normals.buffer == VK_NULL_HANDLE) s.normals = ctx.createHostBuffer(kMinBuffer, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    VkDescriptorImageInfo image{sampler, s.right_zbuffer.view, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
    VkDescriptorBufferInfo buffer{s.normals.buffer, 0, VK_WHOLE_SIZE};
    std::array<VkWriteDescriptorSet, 2> writes{};
    writes[0] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[0].dstSet = s.set;
    writes[0].dstBinding = 0;
    writes[0].descriptorCount = 1;
    writes[0].descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
    writes[0].pImageInfo = &image;
    writes[1] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[1].dstSet = s.set;
    writes[1].dstBinding = 1;
    writes[1].descriptorCount = 1;
    writes[1].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[1].pBufferInfo = &buffer;
    vkUpdateDescriptorSets(ctx.device(), 2, writes.data(), 0, nullptr);
    s.descriptors_stale = false;
  }

  void beginCommands() {
    FACET_VK_CHECK(vkResetCommandBuffer(cmd, 0));
    VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    FACET_VK_CHECK(vkBeginCommandBuffer(cmd, &bi));
  }

  // One view drawn at (x, y) of the framebuffer; `instance` picks its block of normals.
  struct Tile {
    int x = 0, y = 0;
    Push push{};
  };

  // A pass over the framebuffer's area_w x area_h pixels, the model drawn once per tile into its
  // tile_w x tile_h viewport (one tile covering everything for a single view).
  void draw(const Slot& s, VkRenderPass pass, VkFramebuffer fb, VkPipeline pipeline, int area_w, int area_h,
            int tile_w, int tile_h, std::span<const Tile> tiles, std::uint32_t clears_count) {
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
        VkViewport vp{static_cast<float>(tile.x), static_cast<float>(tile.y), static_cast<float>(tile_w),
                      static_cast<float>(tile_h), 0.0f, 1.0f};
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
  static Push basePush(const sensor::StereoCamera& camera, const sensor::SensorLimits& limits, std::size_t faces) {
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

  static void setPose(Push& push, const Eigen::Isometry3d& T_cam_world) {
    const Eigen::Matrix4f m = T_cam_world.matrix().cast<float>();
    std::memcpy(push.T_cam_world, m.data(), sizeof(push.T_cam_world));
  }

  // The right pass (stereo check) and the left pass for every tile, then the copies of the used
  // area_w x area_h pixels into the slot's host buffers.
  void recordTiles(Slot& s, const sensor::StereoCamera& camera, std::span<const Eigen::Isometry3d> T_cam_world,
                   std::span<Tile> tiles, const sensor::SensorLimits& limits, int area_w, int area_h) {
    const int w = camera.left.width, h = camera.left.height;
    if (limits.stereo_check) {
      for (std::size_t t = 0; t < tiles.size(); ++t) setPose(tiles[t].push, camera.T_left_right.inverse() * T_cam_world[t]);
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
  static void cull(Slot& s, const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_cam_world) {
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
  void record(Slot& s, const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_cam_world,
              const sensor::SensorLimits& limits) {
    cull(s, camera, T_cam_world);
    for (const auto& run : s.runs) triangles_drawn += run.second / 3;
    std::array<Tile, 1> tiles{Tile{0, 0, basePush(camera, limits, s.ids.size())}};
    const std::array<Eigen::Isometry3d, 1> poses{T_cam_world};
    recordTiles(s, camera, poses, tiles, limits, width, height);
  }

  // Face indices to IDs, flags, per-face counts and the minimum-size rule, in one pass over the
  // pixels plus one over the pixels of too-small faces.
  void readBack(const Slot& s, const sensor::SensorLimits& limits, Projection& p) const {
    readBackTile(s, limits, 0, 0, width, width, height, p);
  }

  // The output's buffers for a w x h view of the slot's model (the only step of a readback that may
  // allocate, and throw).
  static void sizeOutput(const Slot& s, int w, int h, Projection& p) {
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
  void readBackTile(const Slot& s, const sensor::SensorLimits& limits, int x0, int y0, int stride, int w, int h,
                    Projection& p) const {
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
        if (flags & kMeasurable) ++p.face_pixels[f];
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
        if ((p.flags[k] & kMeasurable) && p.face_pixels[packed[i] & kFaceMask] < min_pixels) p.flags[k] = kTooSmall;
      }
    }
  }

  void run(std::span<const brep::BRep* const> models, const sensor::StereoCamera& camera,
           const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
           std::span<Projection* const> out) {
    if (lost) throw Error("projector: the Vulkan device was lost; create a new Projector", ErrorCode::kBackend);
    try {
      runOnDevice(models, camera, T_world_cam, limits, out);
    } catch (const vk::DeviceLost&) {
      lost = true;
      throw;
    }
  }

  void runMany(const brep::BRep& model, const sensor::StereoCamera& camera,
               const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
               std::vector<Projection>& out) {
    if (lost) throw Error("projector: the Vulkan device was lost; create a new Projector", ErrorCode::kBackend);
    for (std::size_t k = 0; k < T_world_cam.size(); ++k) {
      try {
        internal::checkArguments(camera, T_world_cam[k], limits);
      } catch (const Error& e) {
        throw Error(fmt::format("projectMany: pose {}: {}", k, e.what()), e.code());
      }
    }
    const int w = camera.left.width, h = camera.left.height;
    const std::size_t per_batch =
        static_cast<std::size_t>(std::max(1, kAtlasMax / w)) * static_cast<std::size_t>(std::max(1, kAtlasMax / h));
    try {
      for (std::size_t b = 0; b < T_world_cam.size(); b += per_batch) {
        const std::size_t e = std::min(T_world_cam.size(), b + per_batch);
        runBatch(model, camera, {T_world_cam.begin() + static_cast<std::ptrdiff_t>(b), T_world_cam.begin() + static_cast<std::ptrdiff_t>(e)},
                 limits, out.data() + b);
      }
    } catch (const vk::DeviceLost&) {
      lost = true;
      throw;
    }
  }

  // Views side by side, row by row, in the atlas: one submission.
  void runBatch(const brep::BRep& model, const sensor::StereoCamera& camera,
                const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
                Projection* out) {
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
  void submitForHost() {
    VkMemoryBarrier host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &host, 0, nullptr, 0,
                         nullptr);
    FACET_VK_CHECK(vkEndCommandBuffer(cmd));
    ctx.submitAndWait(cmd, fence);
  }

  void runOnDevice(std::span<const brep::BRep* const> models, const sensor::StereoCamera& camera,
                   const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
                   std::span<Projection* const> out) {
    internal::checkArguments(camera, T_world_cam, limits);
    ensureImages(camera.left.width, camera.left.height);
    const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
    for (std::size_t m = 0; m < models.size(); ++m) upload(slots[m], *models[m], T_cam_world);
    beginCommands();
    triangles_drawn = 0;
    for (std::size_t m = 0; m < models.size(); ++m) record(slots[m], camera, T_cam_world, limits);
    submitForHost();
    if (models.size() == 2 && worker) {
      sizeOutput(slots[1], width, height, *out[1]);  // sized here: the worker's part neither allocates nor throws
      auto second = [&]() noexcept { readBack(slots[1], limits, *out[1]); };
      worker->start(second);
      readBack(slots[0], limits, *out[0]);
      worker->wait();
      return;
    }
    for (std::size_t m = 0; m < models.size(); ++m) readBack(slots[m], limits, *out[m]);
  }
};

VulkanProjector::VulkanProjector(const ProjectorOptions& options) : impl_(std::make_unique<Impl>(options)) {}
VulkanProjector::~VulkanProjector() = default;

void VulkanProjector::run(std::span<const brep::BRep* const> models, const sensor::StereoCamera& camera,
                          const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
                          std::span<Projection* const> out) {
  impl_->run(models, camera, T_world_cam, limits, out);
}

void VulkanProjector::runMany(const brep::BRep& model, const sensor::StereoCamera& camera,
                              const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
                              std::vector<Projection>& out) {
  impl_->runMany(model, camera, T_world_cam, limits, out);
}

std::string VulkanProjector::deviceName() const { return impl_->ctx.deviceName(); }

bool VulkanProjector::deviceLost() const { return impl_->lost; }

ProjectorStats VulkanProjector::stats() const {
  return {impl_->ctx.allocations(), impl_->ctx.submissions(), impl_->triangles_drawn};
}

std::vector<std::string> VulkanProjector::validationMessages() const { return impl_->ctx.validationMessages(); }

}  // namespace facet::gpu
