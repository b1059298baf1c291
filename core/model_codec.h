// A compact binary encoding of task models (core/task_model.h), for snapshots that keep a model
// whose policies are still to be searched (server/service/history.h): Decode(Encode(m)) equals m
// bit for bit. Layout: the start index, then per state its name and per approach its name,
// counts, longest duration, mixture, convolved mixture and transitions. A reader rejects a
// truncated buffer, an out-of-range index, a model with no state, and weights, means or sds that
// are not finite (or a mixture of no weight); it never reads past the end.
#pragma once

#include "core/bytes.h"
#include "core/task_model.h"

namespace a3p::core {

void EncodeTaskModel(const TaskModel& m, ByteWriter& w);
bool DecodeTaskModel(ByteReader& r, TaskModel* m);

}  // namespace a3p::core
