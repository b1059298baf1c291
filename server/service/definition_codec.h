// The stored form of a task definition: the JSON text the service keeps beside the task
// (storage::TaskRecord::definition), written when a definition is PUT and read back at start-up.
// It is the service's own format, not the API's (server/wire/wire.h parses and answers those):
// an object with "profile", "drift", "resolution" when set, "start" when set, and "states" (each
// {"state", "approaches", "terminal"}). Older a3pd wrote the same keys.
#pragma once

#include <string>
#include <string_view>

#include "a3p/status.h"
#include "server/service/types.h"

namespace a3p::server {

std::string EncodeStoredDefinition(const TaskDefinition& def);
// DataLoss when the text is not a definition this code wrote (not JSON, a key of the wrong type,
// an unknown profile or drift mode).
StatusOr<TaskDefinition> DecodeStoredDefinition(std::string_view text);

}  // namespace a3p::server
