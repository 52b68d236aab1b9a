#pragma once
// Helpers shared by the test binaries.
#include <cstdlib>
#include <filesystem>
#include <string>

#include "facet/core/error.hpp"

namespace facet::testing {

/// Runs f and returns the facet::Error message ("" when nothing was thrown).
template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const facet::Error& e) {
    return e.what();
  }
  return "";
}

/// True where the shared data must be present (CI sets FACET_REQUIRE_SHARED_DATA=1: it has
/// ../shared), so that a test that needs it fails there instead of skipping.
inline bool sharedDataRequired() {
  const char* v = std::getenv("FACET_REQUIRE_SHARED_DATA");
  return v != nullptr && std::string(v) != "" && std::string(v) != "0";
}

}  // namespace facet::testing

/// Skips the test, saying which file is missing, where `data_file` (a file under ../shared/data) is
/// absent; fails instead where the data is required (facet::testing::sharedDataRequired()).
#define FACET_SKIP_WITHOUT_DATA(data_file)                                                                      \
  if (const std::filesystem::path facet_data_path_ = (data_file); !std::filesystem::exists(facet_data_path_)) {  \
    if (::facet::testing::sharedDataRequired()) {                                                          \
      FAIL() << "shared data required (FACET_REQUIRE_SHARED_DATA) but not found: " << facet_data_path_.string(); \
    }                                                                                                      \
    GTEST_SKIP() << "shared data not found: " << facet_data_path_.string() << " (../shared/data/)";         \
  }
