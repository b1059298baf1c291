// The snapshot of a task's memory: what replaying its log up to `applied_upto` leaves behind
// (the table, open episodes, history points), as one blob in core/bytes.h's codec. Report-id
// hashes are stored beside it (storage::Store::PutSnapshot), events in their own table.
#pragma once

#include <string>
#include <string_view>

#include "a3p/status.h"
#include "server/service/task_state.h"

namespace a3p::server {

std::string EncodeSnapshot(const TaskState& t);
// Restores the memory of `t` from a blob; DataLoss when the blob is not a snapshot.
Status DecodeSnapshot(std::string_view bytes, TaskState* t);

}  // namespace a3p::server
