// Hand-eye observation loader: any bytes → observations that write back to the same document, or
// facet::Error.
#include <cstdint>
#include <string>

#include "facet/calib/hand_eye_io.hpp"
#include "facet/core/error.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  facet::calib::HandEyeObservations obs;
  try {
    obs = facet::calib::parseObservations(text, "fuzz");
  } catch (const facet::Error&) {
    return 0;
  }
  const std::string once = facet::calib::toJson(obs);
  const std::string twice = facet::calib::toJson(facet::calib::parseObservations(once, "fuzz (written back)"));
  FACET_FUZZ_EXPECT(once == twice, "observations changed in a write/read round trip");
  return 0;
}
