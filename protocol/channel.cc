#include "protocol/channel.h"

namespace evb::protocol {

const char* RejectKindName(RejectKind kind) {
  switch (kind) {
    case RejectKind::kAuth:
      return "auth";
    case RejectKind::kDecode:
      return "decode";
    case RejectKind::kHandler:
      return "handler";
  }
  return "unknown";
}

}  // namespace evb::protocol
