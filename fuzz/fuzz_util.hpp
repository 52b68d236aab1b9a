#pragma once
// Shared by the libFuzzer targets. A target's contract is the library's: bad input ends in
// facet::Error and nothing else. Any other exception escapes to libFuzzer (an uncaught exception
// aborts: a finding), and a broken promise on accepted input traps via FACET_FUZZ_EXPECT.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <system_error>

#include "facet/core/error.hpp"

#define FACET_FUZZ_EXPECT(cond, what)                                   \
  do {                                                                  \
    if (!(cond)) {                                                      \
      std::fprintf(stderr, "facet fuzz: broken promise: %s\n", (what)); \
      std::abort();                                                     \
    }                                                                   \
  } while (0)

namespace facet::fuzz {

/// Aborts naming the first violation when `violations` is not empty.
template <typename Violations>
void expectValid(const Violations& violations, const char* what) {
  if (violations.empty()) return;
  std::fprintf(stderr, "facet fuzz: broken promise: %s: %zu violation(s), first: %s\n", what, violations.size(),
               violations.front().message.c_str());
  std::abort();
}

/// Runs `f` where a facet::Error would be a broken promise (checking accepted input): aborts naming it.
template <typename F>
decltype(auto) expectNoError(F&& f, const char* what) {
  try {
    return f();
  } catch (const facet::Error& e) {
    std::fprintf(stderr, "facet fuzz: broken promise: %s: facet::Error: %s\n", what, e.what());
    std::abort();
  }
}

/// A refusal names what was wrong: a facet::Error with an empty message is a finding too.
inline void expectMessage(const facet::Error& e) {
  FACET_FUZZ_EXPECT(e.what()[0] != '\0', "facet::Error without a message");
}

/// The loaders that take a path get the input through one file per process and name ending (in /dev/shm
/// when there); the ending picks the format where a loader reads it from the name.
/// They are removed when the process ends normally (the replay, libFuzzer's -max_total_time).
inline std::filesystem::path scratchFile(const char* ending) {
  struct Files {
    std::set<std::filesystem::path> paths;
    ~Files() {
      std::error_code ec;
      for (const auto& p : paths) std::filesystem::remove_all(p, ec);
    }
  };
  static Files files;
  static const std::filesystem::path dir =
      std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
  std::filesystem::path path = dir / ("facet-fuzz-" + std::to_string(::getpid()) + ending);
  files.paths.insert(path);
  return path;
}

inline std::filesystem::path writeScratch(const std::uint8_t* data, std::size_t size, const char* ending) {
  std::filesystem::path path = scratchFile(ending);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

/// A loader's text contract: `parse` throws facet::Error, or what it returns writes back to a document that
/// reads back to the same document.
template <typename Parse, typename Write>
void expectRoundTrip(const std::string& text, Parse parse, Write write) {
  decltype(parse(text)) value;
  try {
    value = parse(text);
  } catch (const facet::Error&) {
    return;
  }
  const std::string once = write(value);
  FACET_FUZZ_EXPECT(write(parse(once)) == once, "a document changed in a write/read round trip");
}

/// A file loader's contract: `load(path)` throws facet::Error, or returns a grid (image or organized
/// cloud) whose element count is width x height.
template <typename Load, typename Count>
void expectGridFromFile(const std::uint8_t* data, std::size_t size, const char* extension, Load load, Count count) {
  const auto& path = writeScratch(data, size, extension);
  try {
    const auto grid = load(path);
    FACET_FUZZ_EXPECT(grid.width > 0 && grid.height > 0, "a grid with an empty size was accepted");
    FACET_FUZZ_EXPECT(count(grid) == static_cast<std::size_t>(grid.width) * static_cast<std::size_t>(grid.height),
                      "the element count differs from width x height");
  } catch (const facet::Error&) {}
}

/// Reads bytes of fuzz input as small numbers; past the end it returns zeros.
class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  std::uint8_t byte() { return pos_ < size_ ? data_[pos_++] : 0; }
  int below(int n) { return byte() % n; }
  /// A coordinate on a 1 cm grid in [-1.28, 1.27] m: coincident points and edges come often.
  double coord() { return static_cast<double>(static_cast<std::int8_t>(byte())) * 0.01; }
  bool done() const { return pos_ >= size_; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

}  // namespace facet::fuzz
