// The values a request carries once it has been validated at the edge (server/wire/wire.h,
// server/wire/csv.h): what the Service takes. No JSON, no HTTP.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/table.h"

namespace a3p::server {

// One reported step (docs/api.md, "Outcomes").
struct StepIn {
  std::string state;
  std::optional<std::string> approach;
  double duration = 0.0;
  std::optional<std::string> report_id;
  std::optional<std::string> episode;
  std::optional<std::string> next_state;
  std::optional<std::string> at;
  bool end = false;
  // An import's ordering of the steps of an episode (checked, not stored: docs/api.md, "Import").
  std::optional<std::int64_t> seq;
};

struct StateDefinition {
  std::string state;
  std::vector<std::string> approaches;  // empty: a plain state
  bool terminal = false;
};

// The optional declared shape of a task (PUT /v1/robots/{r}/tasks/{t}).
struct TaskDefinition {
  std::optional<std::string> start;
  std::vector<StateDefinition> states;
  core::Profile profile = core::Profile::kRobust;
  std::optional<double> resolution;                 // the logging step; unset: found from the data
  core::DriftMode drift = core::DriftMode::kAdapt;  // the change-point test (docs/learning.md)
  // The table options this definition asks for (a change of them rebuilds the table).
  core::TableOptions TableOptions() const {
    core::TableOptions o;
    o.learner.resolution = resolution.value_or(0.0);
    o.learner.drift.mode = drift;
    return o;
  }
};

// One row of POST /v1/import: a step and the task it belongs to.
struct ImportRow {
  std::string robot;
  std::string task;
  StepIn step;
  std::int64_t line = 0;        // in the body, from 1
  bool blank_approach = false;  // a CSV row whose approach field is empty (server/wire/csv.h)
};

struct IngestResult {
  std::int64_t accepted = 0;
  std::int64_t duplicates = 0;
  std::vector<core::Event> events;
  // A step whose report id the log holds with another outcome: nothing of the request is stored.
  std::optional<std::size_t> conflict;
};

struct ImportResult {
  std::int64_t accepted = 0;    // steps stored
  std::int64_t duplicates = 0;  // steps already known (their report id, or their row's key)
  std::int64_t conflicts = 0;   // steps left out: their report id was logged with another outcome
  std::int64_t tasks = 0;
  std::int64_t episodes_refused = 0;      // episodes left out whole for a refused row
  std::int64_t episode_rows_refused = 0;  // their rows that were fine in themselves
  std::int64_t unkeyed = 0;  // steps stored without a report id: an import again counts them again
};

struct TaskSummary {
  std::string robot;
  std::string task;
  std::string profile;
  std::int64_t outcomes = 0;
  std::int64_t entries = 0;
  std::int64_t states = 0;
  std::int64_t created_ms = 0;
  std::int64_t last_ms = 0;
  std::int64_t drift_events = 0;      // among the history's kept events (server/service/history.h)
  std::int64_t policies_pending = 0;  // history points whose policies are still being searched
};

}  // namespace a3p::server
