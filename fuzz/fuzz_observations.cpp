// Hand-eye observation loader: any bytes → observations that write back to the same document, or
// facet::Error.
#include <cstdint>
#include <string>

#include "facet/calib/hand_eye_io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  facet::fuzz::expectRoundTrip(
      std::string(reinterpret_cast<const char*>(data), size),
      [](const std::string& text) { return facet::calib::parseObservations(text, "fuzz"); },
      [](const facet::calib::HandEyeObservations& o) { return facet::calib::toJson(o); });
  return 0;
}
