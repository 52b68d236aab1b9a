#pragma once
// Helpers shared by the test binaries.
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

}  // namespace facet::testing
