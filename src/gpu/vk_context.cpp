#include "gpu/vk_context.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include "facet/core/error.hpp"
#include "facet/core/fault.hpp"
#include "gpu/pin_modules.hpp"

namespace facet::gpu::vk {

const char* resultName(VkResult r) {
  switch (r) {
#define FACET_CASE(x) \
  case x:             \
    return #x;
    FACET_CASE(VK_SUCCESS)
    FACET_CASE(VK_NOT_READY)
    FACET_CASE(VK_TIMEOUT)
    FACET_CASE(VK_INCOMPLETE)
    FACET_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
    FACET_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    FACET_CASE(VK_ERROR_INITIALIZATION_FAILED)
    FACET_CASE(VK_ERROR_DEVICE_LOST)
    FACET_CASE(VK_ERROR_MEMORY_MAP_FAILED)
    FACET_CASE(VK_ERROR_LAYER_NOT_PRESENT)
    FACET_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    FACET_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
    FACET_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    FACET_CASE(VK_ERROR_TOO_MANY_OBJECTS)
    FACET_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
#undef FACET_CASE
    default:
      return "VK_ERROR_(unknown)";
  }
}

void fail(const char* call, VkResult r, const char* file, int line) {
  const std::string what = fmt::format("Vulkan: {} failed with {} ({}:{})", call, resultName(r), file, line);
  if (r == VK_ERROR_DEVICE_LOST) throw DeviceLost(what, ErrorCode::kBackend);
  throw Error(what, ErrorCode::kBackend);
}

VKAPI_ATTR VkBool32 VKAPI_CALL Context::onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                  VkDebugUtilsMessageTypeFlagsEXT /*type*/,
                                                  const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    auto* self = static_cast<Context*>(user);
    std::lock_guard lock(self->messages_mutex_);
    self->messages_.emplace_back(data->pMessage != nullptr ? data->pMessage : "(no message)");
  }
  return VK_FALSE;
}

namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

// Whether the Khronos validation layer is installed.
bool validationLayerPresent() {
  std::uint32_t count = 0;
  vkEnumerateInstanceLayerProperties(&count, nullptr);
  std::vector<VkLayerProperties> props(count);
  vkEnumerateInstanceLayerProperties(&count, props.data());
  return std::any_of(props.begin(), props.end(),
                     [](const VkLayerProperties& p) { return std::strcmp(p.layerName, kValidationLayer) == 0; });
}

// Preference among devices no name was asked for: a discrete GPU, then an integrated one, then the rest
// (lavapipe).
int deviceTypeScore(VkPhysicalDeviceType type) {
  return type == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU ? 3 : type == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU ? 2 : 1;
}

}  // namespace

Context::Context(const std::string& device_name, bool validation) {
  validation = validationFromEnvironment(validation);
  createInstance(validation);
  try {
    if (validation) createMessenger();
    choosePhysicalDevice(device_name);
    createDevice();
  } catch (...) {
    destroyInstance();
    throw;
  }
}

bool Context::validationFromEnvironment(bool validation) {
  // FACET_VK_VALIDATION=1 turns the validation layer on; =fatal also makes any message fail the
  // call that caused it (the test suite runs this way).
  if (const char* env = std::getenv("FACET_VK_VALIDATION"); env != nullptr && *env != '\0' && std::string(env) != "0") {
    validation = true;
    fatal_ = std::string(env) == "fatal";
  }
  return validation;
}

VkDebugUtilsMessengerCreateInfoEXT Context::messengerInfo() {
  VkDebugUtilsMessengerCreateInfoEXT dci{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  dci.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  dci.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                    VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  dci.pfnUserCallback = &Context::onMessage;
  dci.pUserData = this;
  return dci;
}

void Context::createInstance(bool validation) {
  pinVulkanModules();
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "facet";
  app.apiVersion = VK_API_VERSION_1_2;
  std::vector<const char*> layers;
  std::vector<const char*> extensions;
  if (validation) {
    if (!validationLayerPresent()) {
      throw Error(
          "Vulkan: validation requested but VK_LAYER_KHRONOS_validation is missing "
          "(install the Debian package vulkan-validationlayers)",
          ErrorCode::kBackend);
    }
    layers.push_back(kValidationLayer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ici.pApplicationInfo = &app;
  ici.enabledLayerCount = static_cast<std::uint32_t>(layers.size());
  ici.ppEnabledLayerNames = layers.data();
  ici.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
  ici.ppEnabledExtensionNames = extensions.data();
  // Chained here too, so that vkCreateInstance and vkDestroyInstance themselves are checked.
  const VkDebugUtilsMessengerCreateInfoEXT dci = messengerInfo();
  if (validation) ici.pNext = &dci;
  const VkResult r = vkCreateInstance(&ici, nullptr, &instance_);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED) {
    throw Error(fmt::format("Vulkan: no usable driver ({}); install the Debian package mesa-vulkan-drivers "
                            "(lavapipe, runs on the CPU) or your GPU's Vulkan driver",
                            resultName(r)),
                ErrorCode::kBackend);
  }
  if (r != VK_SUCCESS) fail("vkCreateInstance", r, __FILE__, __LINE__);
}

void Context::createMessenger() {
  auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
      vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
  const VkDebugUtilsMessengerCreateInfoEXT dci = messengerInfo();
  if (create != nullptr) FACET_VK_CHECK(create(instance_, &dci, nullptr, &messenger_));
}

void Context::choosePhysicalDevice(const std::string& device_name) {
  std::uint32_t count = 0;
  FACET_VK_CHECK(vkEnumeratePhysicalDevices(instance_, &count, nullptr));
  std::vector<VkPhysicalDevice> devices(count);
  FACET_VK_CHECK(vkEnumeratePhysicalDevices(instance_, &count, devices.data()));
  if (devices.empty()) {
    throw Error(
        "Vulkan: no device found; install the Debian package mesa-vulkan-drivers (lavapipe, runs on "
        "the CPU) or your GPU's Vulkan driver",
        ErrorCode::kBackend);
  }
  // FACET_VK_DEVICE overrides the name asked for.
  std::string wanted = device_name;
  if (const char* env = std::getenv("FACET_VK_DEVICE"); env != nullptr && *env != '\0') wanted = env;
  std::string seen;
  int best_score = -1;
  for (VkPhysicalDevice d : devices) {
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(d, &props);
    seen += fmt::format("{}'{}'", seen.empty() ? "" : ", ", props.deviceName);
    if (props.apiVersion < VK_API_VERSION_1_2) continue;
    const int score = !wanted.empty() ? (std::string(props.deviceName).find(wanted) != std::string::npos ? 1 : -1)
                                      : deviceTypeScore(props.deviceType);
    if (score > best_score) {
      best_score = score;
      physical_ = d;
      device_name_ = props.deviceName;
    }
  }
  if (best_score < 0) {
    throw Error(fmt::format("Vulkan: no Vulkan 1.2 device {}(found: {})",
                            wanted.empty() ? "" : fmt::format("matching '{}' ", wanted), seen),
                ErrorCode::kBackend);
  }
  vkGetPhysicalDeviceMemoryProperties(physical_, &memory_props_);
}

void Context::createDevice() {
  std::uint32_t qcount = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &qcount, nullptr);
  std::vector<VkQueueFamilyProperties> qprops(qcount);
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &qcount, qprops.data());
  constexpr VkQueueFlags kNeeded = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;
  bool found = false;
  for (std::uint32_t q = 0; q < qcount && !found; ++q) {
    if ((qprops[q].queueFlags & kNeeded) == kNeeded) {
      queue_family_ = q;
      found = true;
    }
  }
  if (!found) {
    throw Error(fmt::format("Vulkan: device '{}' has no graphics + compute queue", device_name_), ErrorCode::kBackend);
  }
  const float priority = 1.0f;
  VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qci.queueFamilyIndex = queue_family_;
  qci.queueCount = 1;
  qci.pQueuePriorities = &priority;
  VkDeviceCreateInfo dinfo{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  dinfo.queueCreateInfoCount = 1;
  dinfo.pQueueCreateInfos = &qci;
  FACET_VK_CHECK(vkCreateDevice(physical_, &dinfo, nullptr, &device_));
  vkGetDeviceQueue(device_, queue_family_, 0, &queue_);
}

void Context::destroyInstance() {
  if (messenger_ != VK_NULL_HANDLE) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy != nullptr) destroy(instance_, messenger_, nullptr);
  }
  if (instance_ != VK_NULL_HANDLE) vkDestroyInstance(instance_, nullptr);
}

Context::~Context() {
  if (device_ != VK_NULL_HANDLE) vkDestroyDevice(device_, nullptr);
  destroyInstance();
}

std::uint32_t Context::memoryType(std::uint32_t bits, VkMemoryPropertyFlags want, VkMemoryPropertyFlags nice) const {
  for (VkMemoryPropertyFlags flags : {want | nice, want}) {
    for (std::uint32_t i = 0; i < memory_props_.memoryTypeCount; ++i) {
      if ((bits & (1u << i)) && (memory_props_.memoryTypes[i].propertyFlags & flags) == flags) return i;
    }
  }
  throw Error(fmt::format("Vulkan: device '{}' has no suitable memory type", device_name_), ErrorCode::kBackend);
}

VkDeviceMemory Context::allocate(const VkMemoryRequirements& req, VkMemoryPropertyFlags want,
                                 VkMemoryPropertyFlags nice) {
  VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  ai.allocationSize = req.size;
  ai.memoryTypeIndex = memoryType(req.memoryTypeBits, want, nice);
  VkDeviceMemory memory = VK_NULL_HANDLE;
  if (fault::trip(fault::Site::kVulkanAllocation)) {
    fail("vkAllocateMemory (injected fault)", VK_ERROR_OUT_OF_DEVICE_MEMORY, __FILE__, __LINE__);
  }
  FACET_VK_CHECK(vkAllocateMemory(device_, &ai, nullptr, &memory));
  ++allocations_;
  return memory;
}

Buffer Context::createHostBuffer(VkDeviceSize size, VkBufferUsageFlags usage) {
  Buffer b;
  b.size = size;
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = size;
  bi.usage = usage;
  bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  FACET_VK_CHECK(vkCreateBuffer(device_, &bi, nullptr, &b.buffer));
  try {
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(device_, b.buffer, &req);
    b.memory = allocate(req, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT,
                        VK_MEMORY_PROPERTY_HOST_CACHED_BIT);
    FACET_VK_CHECK(vkBindBufferMemory(device_, b.buffer, b.memory, 0));
    FACET_VK_CHECK(vkMapMemory(device_, b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped));
  } catch (...) {
    destroy(b);
    throw;
  }
  return b;
}

Image Context::createImage(std::uint32_t width, std::uint32_t height, VkFormat format, VkImageUsageFlags usage,
                           VkImageAspectFlags aspect) {
  Image img;
  img.format = format;
  VkImageCreateInfo ii{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
  ii.imageType = VK_IMAGE_TYPE_2D;
  ii.format = format;
  ii.extent = {width, height, 1};
  ii.mipLevels = 1;
  ii.arrayLayers = 1;
  ii.samples = VK_SAMPLE_COUNT_1_BIT;
  ii.tiling = VK_IMAGE_TILING_OPTIMAL;
  ii.usage = usage;
  ii.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  FACET_VK_CHECK(vkCreateImage(device_, &ii, nullptr, &img.image));
  try {
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(device_, img.image, &req);
    img.memory = allocate(req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0);
    FACET_VK_CHECK(vkBindImageMemory(device_, img.image, img.memory, 0));
    VkImageViewCreateInfo vi{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    vi.image = img.image;
    vi.viewType = VK_IMAGE_VIEW_TYPE_2D;
    vi.format = format;
    vi.subresourceRange = {aspect, 0, 1, 0, 1};
    FACET_VK_CHECK(vkCreateImageView(device_, &vi, nullptr, &img.view));
  } catch (...) {
    destroy(img);
    throw;
  }
  return img;
}

void Context::destroy(Buffer& b) {
  if (b.buffer != VK_NULL_HANDLE) vkDestroyBuffer(device_, b.buffer, nullptr);
  if (b.memory != VK_NULL_HANDLE) vkFreeMemory(device_, b.memory, nullptr);
  b = Buffer{};
}

void Context::destroy(Image& i) {
  if (i.view != VK_NULL_HANDLE) vkDestroyImageView(device_, i.view, nullptr);
  if (i.image != VK_NULL_HANDLE) vkDestroyImage(device_, i.image, nullptr);
  if (i.memory != VK_NULL_HANDLE) vkFreeMemory(device_, i.memory, nullptr);
  i = Image{};
}

VkShaderModule Context::createShader(const std::uint32_t* code, std::size_t size_bytes) {
  VkShaderModuleCreateInfo si{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  si.codeSize = size_bytes;
  si.pCode = code;
  VkShaderModule m = VK_NULL_HANDLE;
  FACET_VK_CHECK(vkCreateShaderModule(device_, &si, nullptr, &m));
  return m;
}

void Context::submitAndWait(VkCommandBuffer cmd, VkFence fence) {
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  FACET_VK_CHECK(vkResetFences(device_, 1, &fence));
  if (fault::trip(fault::Site::kVulkanSubmission)) {
    fail("vkQueueSubmit (injected fault)", VK_ERROR_OUT_OF_DEVICE_MEMORY, __FILE__, __LINE__);
  }
  if (fault::trip(fault::Site::kVulkanDeviceLost)) {
    fail("vkQueueSubmit (injected fault)", VK_ERROR_DEVICE_LOST, __FILE__, __LINE__);
  }
  FACET_VK_CHECK(vkQueueSubmit(queue_, 1, &si, fence));
  ++submissions_;
  FACET_VK_CHECK(vkWaitForFences(device_, 1, &fence, VK_TRUE, UINT64_MAX));
  if (fatal_) {
    std::lock_guard lock(messages_mutex_);
    if (!messages_.empty()) {
      throw Error(fmt::format("Vulkan validation layer: {}", messages_.front()), ErrorCode::kBackend);
    }
  }
}

std::vector<std::string> Context::validationMessages() const {
  std::lock_guard lock(messages_mutex_);
  return messages_;
}

}  // namespace facet::gpu::vk
