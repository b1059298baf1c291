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
// How far the log of the snapshot's task was compacted (TaskMemory::compacted_upto), read from the
// header every version since 6 keeps in place, so that a snapshot a3pd cannot otherwise read still
// says whether its task's log can rebuild it. 0 for older versions and for what is not a snapshot.
std::int64_t SnapshotCompactedUpto(std::string_view bytes);

}  // namespace a3p::server
