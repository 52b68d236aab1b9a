#include "core/paths.hpp"

#include <cstdlib>

namespace facet::paths {

std::filesystem::path findShipped(const char* env, const char* name, const std::filesystem::path& marker) {
  if (const char* value = std::getenv(env); value != nullptr && *value != '\0') return value;
  auto probe = [&](std::filesystem::path dir) -> std::filesystem::path {
    for (int up = 0; up < 6 && !dir.empty(); ++up) {
      for (const auto& candidate : {dir / name, dir / "share" / "facet" / name}) {
        if (std::filesystem::exists(candidate / marker)) return candidate;
      }
      if (dir == dir.parent_path()) break;
      dir = dir.parent_path();
    }
    return {};
  };
  std::error_code ec;
  if (auto d = probe(std::filesystem::current_path(ec)); !d.empty()) return d;
  if (auto d = probe(std::filesystem::read_symlink("/proc/self/exe", ec).parent_path()); !d.empty()) return d;
  return name;
}

}  // namespace facet::paths
