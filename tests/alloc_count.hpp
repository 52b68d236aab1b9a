#pragma once
// A counting replacement of the global operator new (tests/alloc_count.cpp), for the tests and
// benchmarks that prove a path allocates nothing: link alloc_count.cpp into the binary, read
// allocations() before and after. Counts C++ heap allocations only (operator new / new[]); what C
// libraries (the Vulkan driver, the GLU tessellator) take with malloc is not counted.
#include <cstdint>

namespace facet::testing {

/// operator new calls so far in this process (all threads).
std::uint64_t allocations();

}  // namespace facet::testing
