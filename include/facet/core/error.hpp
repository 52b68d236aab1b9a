#pragma once
/// @file
/// The one exception type facet throws. Every public call either succeeds or throws facet::Error
/// with a message naming the argument, the face or the step that failed; it never ends the process.

#include <stdexcept>
#include <string>

namespace facet {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace facet
