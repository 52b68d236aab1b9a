// The Vulkan projector's device objects (projector_impl.hpp): render passes, pipelines, descriptors,
// the command buffer; the slots' images, framebuffers and host buffers, created when the camera or the
// atlas needs them and grown, never shrunk; the models' triangles and normals uploaded into them.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <vector>

#include "facet/core/error.hpp"
#include "gpu/projector_impl.hpp"
#include "shaders/limits_frag.h"
#include "shaders/raster_vert.h"

namespace facet::gpu {
namespace {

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

VulkanProjector::Impl::Impl(const ProjectorOptions& options) : ctx(options.device_name, options.validation) {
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

void VulkanProjector::Impl::release() {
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

void VulkanProjector::Impl::destroyImages(Slot& s) {
  destroyHandle(s.left_fb, vkDestroyFramebuffer);
  destroyHandle(s.right_fb, vkDestroyFramebuffer);
  for (vk::Image* i : {&s.packed, &s.zbuffer, &s.right_zbuffer}) ctx.destroy(*i);
}

void VulkanProjector::Impl::createPasses() {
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
  left_deps[0] = {VK_SUBPASS_EXTERNAL,
                  0,
                  VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                  VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
                  VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT,
                  VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
                  0};
  left_deps[1] = {0,
                  VK_SUBPASS_EXTERNAL,
                  VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT,
                  VK_PIPELINE_STAGE_TRANSFER_BIT,
                  VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
                  VK_ACCESS_TRANSFER_READ_BIT,
                  0};
  VkRenderPassCreateInfo rpi{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
  rpi.attachmentCount = static_cast<std::uint32_t>(left.size());
  rpi.pAttachments = left.data();
  rpi.subpassCount = 1;
  rpi.pSubpasses = &left_sub;
  rpi.dependencyCount = static_cast<std::uint32_t>(left_deps.size());
  rpi.pDependencies = left_deps.data();
  FACET_VK_CHECK(vkCreateRenderPass(ctx.device(), &rpi, nullptr, &left_pass));

  // Right: depth only, then sampled by the left pass.
  VkAttachmentDescription right =
      attachment(kZBufferFormat, VK_ATTACHMENT_STORE_OP_STORE, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
  VkAttachmentReference right_depth{0, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
  VkSubpassDescription right_sub{};
  right_sub.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
  right_sub.pDepthStencilAttachment = &right_depth;
  std::array<VkSubpassDependency, 2> right_deps{};
  right_deps[0] = {VK_SUBPASS_EXTERNAL,
                   0,
                   VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT,
                   VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT,
                   VK_ACCESS_SHADER_READ_BIT,
                   VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
                   0};
  right_deps[1] = {0,
                   VK_SUBPASS_EXTERNAL,
                   VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT,
                   VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT,
                   VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
                   VK_ACCESS_SHADER_READ_BIT,
                   0};
  rpi.attachmentCount = 1;
  rpi.pAttachments = &right;
  rpi.pSubpasses = &right_sub;
  rpi.dependencyCount = static_cast<std::uint32_t>(right_deps.size());
  rpi.pDependencies = right_deps.data();
  FACET_VK_CHECK(vkCreateRenderPass(ctx.device(), &rpi, nullptr, &right_pass));
}

void VulkanProjector::Impl::createPipelines() {
  VkDevice d = ctx.device();
  std::array<VkDescriptorSetLayoutBinding, 2> b{
      VkDescriptorSetLayoutBinding{0, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_FRAGMENT_BIT,
                                   nullptr},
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

VkPipeline VulkanProjector::Impl::createPipeline(VkShaderModule vert, VkShaderModule frag, VkRenderPass pass,
                                                 std::uint32_t colors) {
  std::array<VkPipelineShaderStageCreateInfo, 2> stages{};
  stages[0] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
               nullptr,
               0,
               VK_SHADER_STAGE_VERTEX_BIT,
               vert,
               "main",
               nullptr};
  stages[1] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
               nullptr,
               0,
               VK_SHADER_STAGE_FRAGMENT_BIT,
               frag,
               "main",
               nullptr};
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

void VulkanProjector::Impl::createDescriptors() {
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

void VulkanProjector::Impl::createCommands() {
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

VkFramebuffer VulkanProjector::Impl::framebuffer(VkRenderPass pass, std::initializer_list<VkImageView> views, int w,
                                                 int h) {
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
void VulkanProjector::Impl::ensureImages(int w, int h) {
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

void VulkanProjector::Impl::createImages() {
  for (Slot& s : slots) createSlotImages(s, width, height);
  prepareRightZBuffers({&slots[0], &slots[1]});
}

void VulkanProjector::Impl::createSlotImages(Slot& s, int width_px, int height_px) {
  const auto w = static_cast<std::uint32_t>(width_px), h = static_cast<std::uint32_t>(height_px);
  const VkImageUsageFlags color = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  s.packed = ctx.createImage(w, h, kPackedFormat, color, VK_IMAGE_ASPECT_COLOR_BIT);
  s.zbuffer = ctx.createImage(w, h, kZBufferFormat,
                              VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                              VK_IMAGE_ASPECT_DEPTH_BIT);
  s.right_zbuffer =
      ctx.createImage(w, h, kZBufferFormat, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT,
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
void VulkanProjector::Impl::prepareRightZBuffers(std::initializer_list<Slot*> fresh) {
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
  vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT, 0, 0, nullptr, 0,
                       nullptr, static_cast<std::uint32_t>(barriers.size()), barriers.data());
  FACET_VK_CHECK(vkEndCommandBuffer(cmd));
  ctx.submitAndWait(cmd, fence);
  for (Slot* s : fresh) writeDescriptors(*s);
}

// The atlas grows to hold w x h pixels and never shrinks (a planner asks for the same batch each view).
void VulkanProjector::Impl::ensureAtlas(int w, int h) {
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
bool VulkanProjector::Impl::ensureBuffer(vk::Buffer& b, VkDeviceSize bytes, VkBufferUsageFlags usage) {
  bytes = std::max(bytes, kMinBuffer);
  if (b.buffer != VK_NULL_HANDLE && b.size >= bytes) return false;
  const VkDeviceSize size = std::max(bytes, 2 * b.size);
  ctx.destroy(b);
  b = ctx.createHostBuffer(size, usage);
  return true;
}

void VulkanProjector::Impl::upload(Slot& s, const brep::BRep& model, const Eigen::Isometry3d& T_cam_world) {
  uploadMesh(s, model, 1);
  writeNormals(s, model, T_cam_world.linear(), 0);
  if (s.descriptors_stale) writeDescriptors(s);
}

// The model's triangles (kept while the same B-Rep comes again) and room for `views` blocks of
// camera-frame normals.
void VulkanProjector::Impl::uploadMesh(Slot& s, const brep::BRep& model, std::size_t views) {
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
void VulkanProjector::Impl::writeNormals(Slot& s, const brep::BRep& model, const Eigen::Matrix3d& R_cam_world,
                                         std::size_t view) {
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

void VulkanProjector::Impl::writeDescriptors(Slot& s) {
  if (s.normals.buffer == VK_NULL_HANDLE)
    s.normals = ctx.createHostBuffer(kMinBuffer, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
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

}  // namespace facet::gpu
