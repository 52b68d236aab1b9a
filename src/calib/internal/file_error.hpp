#pragma once
// Errors of the calibration file readers. Not API.
#include "facet/core/error.hpp"

namespace facet::calib::internal {

/// Runs `read` (the body of a file reader) and rethrows any facet::Error it throws, message and
/// location kept, as ErrorCode::kInvalidFile: a bad plate or robot table inside a file is a bad file.
template <typename Read>
auto asFileError(Read&& read) -> decltype(read()) {
  try {
    return read();
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kInvalidFile) throw;
    throw Error(e.what(), ErrorCode::kInvalidFile, e.where());
  }
}

}  // namespace facet::calib::internal
