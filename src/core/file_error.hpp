#pragma once
// The boundary of a file reader (robot tables, calibration files, tracker configs and states, the
// object database). Not API.
#include "facet/core/error.hpp"

namespace facet::core {

/// Runs `read` (the body of a file reader). A facet::Error it throws passes on with its message and
/// where() kept; a value the reader's checks refused (ErrorCode::kInvalidArgument) passes on as
/// ErrorCode::kInvalidFile, because a bad value inside a file is a bad file (what the readers'
/// headers promise). Every other code (kBackend, kInvalidModel, ...) passes on unchanged. This is
/// the one place an error's code changes on its way out; everywhere else context is added with
/// Error::withContext, which keeps the code.
template <typename Read>
auto asFileError(Read&& read) -> decltype(read()) {
  try {
    return read();
  } catch (const Error& e) {
    if (e.code() != ErrorCode::kInvalidArgument) throw;
    throw Error(e.what(), ErrorCode::kInvalidFile, e.where());
  }
}

}  // namespace facet::core
