// The JSON codec: the only place that knows nlohmann_json. Requests are parsed (non-throwing) and
// validated field by field into typed values, with every problem named by JSON pointer; responses
// are encoded from typed values. The shapes are those of schemas/*.json (SPEC §4).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "a3p/status.h"
#include "core/policy.h"
#include "server/service.h"

namespace a3p::server::wire {

struct FieldError {
  std::string pointer;
  std::string message;
};

// An error answer (RFC 9457 problem+json).
struct Problem {
  int http = 400;
  StatusCode code = StatusCode::kInvalidArgument;
  std::string title;
  std::string detail;
  std::vector<FieldError> errors;
};

struct Limits {
  std::size_t max_batch = 10000;  // outcomes or steps per request
  int max_depth = 32;             // JSON nesting
};

Problem ProblemFrom(const Status& s);
Problem BadRequest(std::string detail, std::vector<FieldError> errors = {});
std::string EncodeProblem(const Problem& p);

// POST .../outcomes: one outcome object or {"outcomes": [...]}.
std::optional<Problem> ParseOutcomes(std::string_view body, const Limits& limits,
                                     std::vector<StepIn>* out);
// POST .../episodes: {"episode": id, "steps": [...]}; the last step ends the episode.
std::optional<Problem> ParseEpisode(std::string_view body, const Limits& limits,
                                    std::vector<StepIn>* out);
// PUT .../tasks/{t}: the definition and its canonical JSON (what is stored).
std::optional<Problem> ParseDefinition(std::string_view body, const Limits& limits,
                                       TaskDefinition* out, std::string* canonical);
StatusOr<TaskDefinition> ParseStoredDefinition(std::string_view json);
// One NDJSON import line: an outcome object with "robot" and "task".
std::optional<FieldError> ParseImportLine(std::string_view line, const Limits& limits,
                                          ImportRow* out);

std::string EncodeIngest(const IngestResult& r);
std::string EncodeTable(const TaskState& t);
std::string EncodeTaskInfo(const TaskState& t);
std::string EncodeHistory(const TaskState& t);
std::string EncodeTaskList(const std::optional<std::string>& robot,
                           const std::vector<TaskSummary>& tasks);
std::string EncodeRobots(const std::vector<TaskSummary>& tasks);
std::string EncodeSummary(const std::vector<TaskSummary>& tasks);

struct DecisionAnswer {
  std::string state;
  double risk = 0.0;
  std::optional<double> deadline;
  bool explored = false;
  int chosen = -1;  // approach index in the state's model
  core::DecisionResult result;
  std::vector<core::ModeInfo> outliers;  // the chosen approach's outlier modes
  // Set when exploration chose an approach the definition names but nobody has tried: the
  // figures are then those of the best approach, and the answer says `untried`.
  std::optional<std::string> untried;
};

// a3pd's settings from --config FILE (JSON); unknown keys are errors.
struct Config {
  std::optional<std::string> listen, db, durability;
  std::optional<std::int64_t> threads, max_body, snapshot_every, max_batch;
  std::optional<bool> log_requests;
};
std::optional<std::string> ParseConfig(std::string_view text, Config* out);
std::string EncodeDecision(const core::TaskModel& m, const DecisionAnswer& d);
std::string EncodePolicy(const core::TaskModel& m, double risk, const core::PolicyResult& p);
std::string EncodeRiskCurve(const core::TaskModel& m, const core::RiskCurve& c);

struct ExploreAnswer {
  std::string state;
  std::string approach;
  std::string greedy;       // the approach the greedy rule chose
  std::string greedy_rule;  // "q" or "risk"
  bool explored = false;
  std::vector<std::pair<std::string, double>> urgency;  // per candidate, in order
};
std::string EncodeExplore(const ExploreAnswer& a);

struct ImportAnswer {
  std::string mode;
  std::int64_t rows = 0;
  std::int64_t accepted = 0;
  std::int64_t duplicates = 0;
  std::int64_t rejected_count = 0;
  std::int64_t tasks = 0;
  struct Rejected {
    std::int64_t line = 0;
    std::string field;
    std::string reason;
  };
  std::vector<Rejected> rejected;  // the first ones
};
std::string EncodeImport(const ImportAnswer& a);
std::string EncodeHealth(bool ok, std::string_view what);

// RFC 3339 (UTC, milliseconds) of a Unix time in ms.
std::string Rfc3339(std::int64_t ms);

}  // namespace a3p::server::wire
