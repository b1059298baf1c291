// FencedStore: the Store of one a3pd node of a cluster (docs/ops.md, "Running a cluster"). It
// forwards to the node's own store and fences every write of a task's data — outcomes,
// snapshots, report keys, events, definitions, deletions — by the task's lease, in the write's
// own transaction: before COMMIT it asks the database (Store::LostLeases) whether this node still
// holds each task it wrote at the epoch its memory of the task was loaded under, and keeps those
// lease rows locked until COMMIT, so no takeover commits in between. A transaction that wrote a
// task this node does not hold (any more) is rolled back, whole, and answers Unavailable: a node
// that was paused or cut off past its lease never writes for the task again. Outcome rows carry
// their epoch into the log (LogRow::epoch).
//
// A write outside a transaction (a definition, derived events, a snapshot or deletion's
// savepoint) gets a transaction of its own, so it is fenced the same way. Creating a task
// (EnsureTask) is not fenced: it names the task, it writes none of its data. Reads and the lease
// calls pass through.
//
// Thread safety: as the Store it wraps (callers serialise).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "storage/store.h"

namespace a3p::storage {

struct Fence {
  std::string owner;  // this node's name
  // The epoch this node may write `task` under: its memory's, while it trusts the lease; nullopt
  // when the task is not this node's to write.
  std::function<std::optional<std::int64_t>(std::int64_t task)> epoch_of;
  // The tasks a commit found taken over (their leases are lost: the node drops them).
  std::function<void(std::span<const std::int64_t> tasks)> lost;
};

std::unique_ptr<Store> MakeFencedStore(std::unique_ptr<Store> inner, Fence fence);

}  // namespace a3p::storage
