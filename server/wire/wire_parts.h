// The JSON parts several answers share (defined in server/wire/wire_encode.cc), for the encoders of
// server/wire_*.cc only: the rest of the daemon sees server/wire/wire.h.
#pragma once

#include <nlohmann/json.hpp>

#include "core/policy.h"
#include "core/table.h"
#include "server/service/task_state.h"
#include "server/service/types.h"

namespace a3p::server::wire::parts {

using ojson = nlohmann::ordered_json;

ojson EventJson(const core::Event& e);
ojson DriftJson(const core::DriftInfo& d);
// A policy's figures, mixture and intervals.
ojson ResultJson(const core::PolicyResult& r);
// {state: approach} over the states the policy reaches.
ojson PolicyMap(const core::TaskModel& m, const core::Policy& p);
ojson SummaryJson(const TaskSummary& s);
// The members every answer about one task opens with.
ojson TaskHeader(const TaskState& t);

}  // namespace a3p::server::wire::parts
