#pragma once
// What the parameter-file tests share: counting a document's fields, and the refusal a reader gives.
#include <gtest/gtest.h>

#include <cstddef>
#include <string>

#include <nlohmann/json.hpp>

#include "facet/core/error.hpp"
#include "test_util.hpp"

/// Inside a round-trip test with `back` (read back), `set` (written) and `fresh` (defaults) and a
/// counter `checked`: the field round-tripped and the test set it to something other than the default
/// (expectRoundTripped, test_util.hpp); the counter is compared with the written document's fields.
#define FACET_EXPECT_ROUND_TRIP(field) \
  (++checked, ::facet::testing::expectRoundTripped(#field, back.field, set.field, fresh.field))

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
