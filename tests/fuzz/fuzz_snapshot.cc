// Stored task snapshots (server/service/snapshot.h, core/codec.h): a corrupt or hostile blob in the
// database is refused with a Status, never read past its end.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "server/service/snapshot.h"
#include "server/service/task_state.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace a3p::server;
  const std::unique_ptr<TaskState> t =
      NewTaskState({1, "r", "t", size > 0 && data[0] % 2 ? "paper" : "robust", std::nullopt, 0});
  (void)DecodeSnapshot(std::string_view(reinterpret_cast<const char*>(data), size), t.get());
  return 0;
}
