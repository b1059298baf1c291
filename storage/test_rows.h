// Log rows for the storage tests.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "storage/store.h"

namespace a3p::storage {

// A row of `task` at duration `d`, with a report id when given.
inline LogRow Row(std::int64_t task, double d, std::optional<std::string> rid = std::nullopt) {
  LogRow r;
  r.task_id = task;
  r.state = "NAV";
  r.approach = "auto";
  r.duration = d;
  r.report_id = rid;
  if (rid) r.report_key = KeyOfReportId(*rid);
  r.received_ms = 1;
  return r;
}

}  // namespace a3p::storage
