#pragma once
// Internal: finding facet's shipped folders (calib/, data/) from a source tree, a build tree or an
// installed prefix.
#include <filesystem>

namespace facet::paths {

/// `$env` when set; else the first folder `<dir>/<name>` holding `marker`, for dir = the working
/// directory, the executable's folder and their parents, and `<prefix>/share/facet`; else `name`.
std::filesystem::path findShipped(const char* env, const char* name, const std::filesystem::path& marker);

}  // namespace facet::paths
