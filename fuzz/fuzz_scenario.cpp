// Scenario loader: any bytes → a scenario that writes back to the same document, or facet::Error.
#include <cstdint>
#include <string>

#include "facet/sim/scenario.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  facet::fuzz::expectRoundTrip(
      std::string(reinterpret_cast<const char*>(data), size),
      [](const std::string& text) { return facet::sim::parseScenario(text, "fuzz"); },
      [](const facet::sim::Scenario& s) { return facet::sim::toJson(s); });
  return 0;
}
