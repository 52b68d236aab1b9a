#pragma once
// What the parameter-file tests share: counting a document's fields, and the refusal a reader gives.
#include <gtest/gtest.h>

#include <cstddef>
#include <string>

#include <nlohmann/json.hpp>

#include "facet/core/error.hpp"

namespace facet::testing {

/// Leaf values of a JSON document (an object's members counted through, an array or a value as one).
inline std::size_t leaves(const nlohmann::json& j) {
  if (!j.is_object()) return 1;
  std::size_t n = 0;
  for (const auto& child : j) n += leaves(child);
  return n;
}

/// The error a reader gives for `read()`, which must be kInvalidFile; "accepted" when there is none.
template <typename F>
std::string refusal(F&& read) {
  try {
    read();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidFile) << e.what();
    return e.what();
  }
  return "accepted";
}

}  // namespace facet::testing
