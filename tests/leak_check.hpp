#pragma once
// The deliberate leak of the LeakSanitizer tests (test_leak_check*.cpp), sanitize preset only.
#ifdef FACET_SANITIZED
#include <sanitizer/lsan_interface.h>

#include <cstdint>

namespace facet::testing {

/// Hides the only pointer to a block (LSan scans memory for pointers), asks for a leak check, then
/// un-hides and frees it, so that the check at exit stays clean. Returns the check's answer: 1 when
/// LeakSanitizer found the block (it is on), 0 when not.
inline int leakCheckWithOneHiddenBlock() {
  constexpr std::uintptr_t kMask = 0x5a5a5a5a5a5a5a5aull;
  volatile std::uintptr_t hidden = reinterpret_cast<std::uintptr_t>(new int[64]) ^ kMask;
  const int leaks = __lsan_do_recoverable_leak_check();
  delete[] reinterpret_cast<int*>(hidden ^ kMask);
  return leaks;
}

}  // namespace facet::testing
#endif
