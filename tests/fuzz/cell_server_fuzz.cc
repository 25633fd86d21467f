// libFuzzer: what `binpick cell serve` takes from a client (app/cell_rpc/messages.h): an
// execute request's wire bytes, checked before the cell sees it.
#include <cstddef>
#include <cstdint>

#include "app/cell_rpc/messages.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  binpick::cell_rpc::pb::ExecuteRequest m;
  if (!m.ParseFromArray(data, static_cast<int>(size))) return 0;
  const auto request = binpick::cell_rpc::FromProto(m);
  if (request) {
    // what passed the checks round-trips
    const auto again = binpick::cell_rpc::FromProto(
        binpick::cell_rpc::ToProto(request.value(), m.approach_distance()));
    if (!again) __builtin_trap();
  }
  return 0;
}
