// B-Rep JSON loader: any bytes → a valid B-Rep that round-trips exactly, or facet::Error.
#include <cstdint>
#include <string>

#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  facet::brep::BRep model;
  try {
    model = facet::brep::fromJson(text);
  } catch (const facet::Error&) {
    return 0;
  }
  facet::fuzz::expectValid(model.validate(), "fromJson returned a B-Rep that fails validate()");
  const std::string once = facet::brep::toJson(model);
  const std::string twice = facet::brep::toJson(facet::brep::fromJson(once));
  FACET_FUZZ_EXPECT(once == twice, "toJson(fromJson(toJson(b))) differs from toJson(b)");
  return 0;
}
