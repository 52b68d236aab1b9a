// Under AddressSanitizer only: keeps the Vulkan drivers and layers loaded for the life of the process,
// so that LeakSanitizer can check every binary that uses Vulkan.
//
// The loader dlopens every installed driver (ICD) and layer at vkCreateInstance and dlcloses them at
// vkDestroyInstance. A driver's process-wide caches (Mesa's lavapipe keeps some blocks for the life of
// the process and frees them at exit) are then referenced only from a module that is no longer mapped:
// LeakSanitizer, which runs at exit, sees blocks allocated by "<unknown module>" that nothing points to
// and reports them as leaks. Opening each driver and layer once more with RTLD_NODELETE keeps its
// globals mapped, so its caches stay reachable and its frames symbolise; a block that the driver really
// loses (or that facet forgets to destroy) is still reported. The manifests are read where the loader
// reads them (VK_DRIVER_FILES / VK_ICD_FILENAMES if set, else the standard folders).
#include "gpu/pin_modules.hpp"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define FACET_PIN_VULKAN_MODULES 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define FACET_PIN_VULKAN_MODULES 1
#endif

#ifdef FACET_PIN_VULKAN_MODULES
#include <dlfcn.h>

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>
#endif

namespace facet::gpu::vk {

#ifdef FACET_PIN_VULKAN_MODULES
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> splitPaths(const char* list) {
  std::vector<fs::path> paths;
  std::stringstream in(list);
  for (std::string item; std::getline(in, item, ':');) {
    if (!item.empty()) paths.emplace_back(item);
  }
  return paths;
}

std::vector<fs::path> manifests() {
  std::vector<fs::path> files;
  const char* drivers = std::getenv("VK_DRIVER_FILES");
  if (drivers == nullptr) drivers = std::getenv("VK_ICD_FILENAMES");
  std::vector<std::string> folders = {"vulkan/explicit_layer.d", "vulkan/implicit_layer.d"};
  if (drivers != nullptr) {
    files = splitPaths(drivers);
  } else {
    folders.emplace_back("vulkan/icd.d");
  }
  for (const char* root : {"/usr/local/share", "/usr/share", "/etc"}) {
    for (const std::string& folder : folders) {
      std::error_code ec;
      for (const auto& entry : fs::directory_iterator(fs::path(root) / folder, ec)) {
        if (entry.path().extension() == ".json") files.push_back(entry.path());
      }
    }
  }
  return files;
}

// The library a manifest names: an absolute path, a path relative to the manifest, or a plain file
// name for the dynamic linker's search.
std::string libraryOf(const fs::path& manifest) {
  std::ifstream in(manifest);
  const nlohmann::json doc = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!doc.is_object()) return {};
  for (const char* section : {"ICD", "layer"}) {
    const auto it = doc.find(section);
    if (it == doc.end() || !it->is_object() || !it->contains("library_path")) continue;
    const auto& path = (*it)["library_path"];
    if (!path.is_string()) return {};
    const fs::path library = path.get<std::string>();
    if (library.is_absolute() || !library.has_parent_path()) return library.string();
    return (manifest.parent_path() / library).string();
  }
  return {};
}

}  // namespace

void pinVulkanModules() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (const fs::path& manifest : manifests()) {
      const std::string library = libraryOf(manifest);
      // A driver that cannot be opened here cannot be opened by the loader either: nothing to keep.
      if (!library.empty()) dlopen(library.c_str(), RTLD_LAZY | RTLD_LOCAL | RTLD_NODELETE);
    }
  });
}
#else
void pinVulkanModules() {}
#endif

}  // namespace facet::gpu::vk
