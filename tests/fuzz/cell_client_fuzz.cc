// libFuzzer: what binpick's client takes from a cell server (app/cell_rpc/messages.h). The
// first byte picks the message; the rest is its wire bytes. Every input must end in a value or
// an error value: never a crash, a leak or undefined behaviour.
#include <cstddef>
#include <cstdint>

#include "app/cell_rpc/messages.h"

namespace pb = binpick::cell_rpc::pb;
using binpick::cell_rpc::FromProto;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t kind = data[0] % 4;
  const void* bytes = data + 1;
  const int n = static_cast<int>(size - 1);
  switch (kind) {
    case 0: {
      pb::DescribeReply m;
      if (m.ParseFromArray(bytes, n)) (void)FromProto(m);
      break;
    }
    case 1: {
      pb::CaptureReply m;
      if (m.ParseFromArray(bytes, n)) (void)FromProto(m);
      break;
    }
    case 2: {
      pb::Outcome m;
      if (m.ParseFromArray(bytes, n)) (void)FromProto(m);
      break;
    }
    default: {
      pb::PileState m;
      if (m.ParseFromArray(bytes, n)) (void)FromProto(m);
      break;
    }
  }
  return 0;
}
