#pragma once
// Internal Vulkan plumbing of the projector: instance, device, queue, memory and one-off commands.
// A failed Vulkan call throws facet::Error (ErrorCode::kBackend) naming the call, the VkResult, file
// and line.
#include <vulkan/vulkan.h>

#include "facet/core/error.hpp"

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

namespace facet::gpu::vk {

const char* resultName(VkResult r);
/// Thrown for VK_ERROR_DEVICE_LOST: the device cannot be used again, a new one must be opened.
struct DeviceLost : Error {
  using Error::Error;
};
[[noreturn]] void fail(const char* call, VkResult r, const char* file, int line);

#define FACET_VK_CHECK(call)                                                                                 \
  do {                                                                                                       \
    const VkResult facet_vk_result_ = (call);                                                                \
    if (facet_vk_result_ != VK_SUCCESS) ::facet::gpu::vk::fail(#call, facet_vk_result_, __FILE__, __LINE__); \
  } while (0)

struct Buffer {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VkDeviceSize size = 0;
  void* mapped = nullptr;  // host-visible buffers stay mapped
};

struct Image {
  VkImage image = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VkImageView view = VK_NULL_HANDLE;
  VkFormat format = VK_FORMAT_UNDEFINED;
};

class Context {
 public:
  Context(const std::string& device_name, bool validation);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  std::uint32_t queueFamily() const { return queue_family_; }
  const std::string& deviceName() const { return device_name_; }

  /// Host-visible, coherent (and cached where offered) buffer, persistently mapped.
  Buffer createHostBuffer(VkDeviceSize size, VkBufferUsageFlags usage);
  Image createImage(std::uint32_t width, std::uint32_t height, VkFormat format, VkImageUsageFlags usage,
                    VkImageAspectFlags aspect);
  void destroy(Buffer& b);
  void destroy(Image& i);
  VkShaderModule createShader(const std::uint32_t* code, std::size_t size_bytes);

  /// Submits and waits; counts submissions.
  void submitAndWait(VkCommandBuffer cmd, VkFence fence);

  std::uint64_t allocations() const { return allocations_; }
  std::uint64_t submissions() const { return submissions_; }
  std::vector<std::string> validationMessages() const;

 private:
  // The constructor's steps, in order. On a throw after createInstance the constructor calls
  // destroyInstance.
  /// FACET_VK_VALIDATION overrides `validation` (and sets fatal_); returns whether to validate.
  bool validationFromEnvironment(bool validation);
  /// The instance, with the validation layer and debug-utils extension when validating.
  void createInstance(bool validation);
  /// The messenger that collects validation messages (onMessage).
  void createMessenger();
  /// The best Vulkan 1.2 device (the one named, else discrete > integrated > other) and its memory types.
  void choosePhysicalDevice(const std::string& device_name);
  /// The logical device with one graphics + compute queue.
  void createDevice();
  /// Messenger and instance, where created.
  void destroyInstance();
  /// Messenger settings: warnings and errors of every message type go to onMessage.
  VkDebugUtilsMessengerCreateInfoEXT messengerInfo();

  std::uint32_t memoryType(std::uint32_t bits, VkMemoryPropertyFlags want, VkMemoryPropertyFlags nice) const;
  VkDeviceMemory allocate(const VkMemoryRequirements& req, VkMemoryPropertyFlags want, VkMemoryPropertyFlags nice);
  static VKAPI_ATTR VkBool32 VKAPI_CALL onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                  VkDebugUtilsMessageTypeFlagsEXT type,
                                                  const VkDebugUtilsMessengerCallbackDataEXT* data, void* user);

  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  std::uint32_t queue_family_ = 0;
  VkPhysicalDeviceMemoryProperties memory_props_{};
  std::string device_name_;
  std::uint64_t allocations_ = 0;
  std::uint64_t submissions_ = 0;
  bool fatal_ = false;
  mutable std::mutex messages_mutex_;
  std::vector<std::string> messages_;
};

}  // namespace facet::gpu::vk
