#include "facet/core/error.hpp"

namespace facet {

std::string_view errorCodeName(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return "invalid-argument";
    case ErrorCode::kInvalidFile:
      return "invalid-file";
    case ErrorCode::kInvalidFace:
      return "invalid-face";
    case ErrorCode::kInvalidHole:
      return "invalid-hole";
    case ErrorCode::kInvalidModel:
      return "invalid-model";
    case ErrorCode::kBackend:
      return "backend";
    case ErrorCode::kDiverged:
      return "diverged";
    case ErrorCode::kRefused:
      return "refused";
  }
  return "unknown";
}

}  // namespace facet
