// Scenario loader: any bytes → a scenario that writes back to the same document, or facet::Error.
#include <cstdint>
#include <string>

#include "facet/core/error.hpp"
#include "facet/sim/scenario.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  facet::sim::Scenario scenario;
  try {
    scenario = facet::sim::parseScenario(text, "fuzz");
  } catch (const facet::Error&) {
    return 0;
  }
  const std::string once = facet::sim::toJson(scenario);
  const std::string twice = facet::sim::toJson(facet::sim::parseScenario(once, "fuzz (written back)"));
  FACET_FUZZ_EXPECT(once == twice, "toJson(parseScenario(toJson(s))) differs from toJson(s)");
  return 0;
}
