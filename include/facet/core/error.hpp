#pragma once
/// @file
/// The one exception type facet throws. Every public call either succeeds or throws facet::Error
/// with a message naming the argument, the face or the step that failed; it never ends the process.
///
/// The message is for people. Programs branch on the fields: code() says what kind of problem it is,
/// where() which face, hole or element of the input it concerns when there is one. No caller inside
/// facet parses a message, and none should outside it.

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace facet {

enum class ErrorCode {
  kInvalidArgument,  ///< a parameter, option or value outside what the call accepts
  kInvalidFile,      ///< a file that cannot be opened, read, parsed or written
  kInvalidFace,      ///< a face of a B-Rep's input that cannot be built (where().face says which)
  kInvalidHole,      ///< a hole of a face that cannot be built (where().face and where().hole)
  kInvalidModel,     ///< a built B-Rep that fails its validity check
  kBackend,          ///< the GPU backend (Vulkan) failed or is missing
  kDiverged,         ///< an iterative solve (calibration, reconstruction) did not reach an answer
  kRefused,          ///< a view that does not fit the world model within the registration's bound
};

/// Printable name of a code ("invalid-face", ...), stable for logs and JSON.
std::string_view errorCodeName(ErrorCode code);

/// The part of the input an error concerns, where that is known.
struct ErrorLocation {
  std::optional<std::uint32_t> face;    ///< face ID (brep::FaceId)
  std::optional<std::size_t> hole;      ///< hole index within that face's input, from 0
  std::optional<std::int64_t> element;  ///< half-edge, vertex, view or row index, by context
};

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what, ErrorCode code = ErrorCode::kInvalidArgument, ErrorLocation where = {})
      : std::runtime_error(what), code_(code), where_(where) {}

  ErrorCode code() const noexcept { return code_; }
  const ErrorLocation& where() const noexcept { return where_; }

  /// The same error with `context` in front of its message ("<context>: <message>"): code and where()
  /// are kept. The one way facet adds context to an error it passes on:
  /// `catch (const Error& e) { throw e.withContext(name); }`.
  Error withContext(std::string_view context) const {
    std::string text(context);
    text += ": ";
    text += what();
    return Error(text, code_, where_);
  }

 private:
  ErrorCode code_;
  ErrorLocation where_;
};

}  // namespace facet
