#pragma once
// Under AddressSanitizer, keeps every installed Vulkan driver and layer loaded for the life of the
// process so that LeakSanitizer sees their globals (src/gpu/pin_modules.cpp says why); otherwise does
// nothing. Called before the first vkCreateInstance.

namespace facet::gpu::vk {

void pinVulkanModules();

}  // namespace facet::gpu::vk
