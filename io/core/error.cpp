#include "io/core/error.h"

namespace reenact {

const char* to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::kUsage: return "usage";
    case ErrorCode::kInput: return "input";
    case ErrorCode::kConfig: return "config";
    case ErrorCode::kModel: return "model";
    case ErrorCode::kNoPerson: return "no-person";
    case ErrorCode::kOutput: return "output";
    case ErrorCode::kInterrupted: return "interrupted";
    case ErrorCode::kTerminated: return "terminated";
    case ErrorCode::kInternal: return "internal";
  }
  return "unknown";
}

}  // namespace reenact
