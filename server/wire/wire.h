// The JSON codec of the API: with server/wire/json_fields.h and server/wire/problem.cc, the only
// code that knows nlohmann_json. Requests are parsed (non-throwing) and validated field by field
// into the typed values of server/service/types.h, with every problem named by JSON pointer;
// answers are encoded from typed values. The shapes are those of schemas/*.json (docs/api.md).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "a3p/status.h"
#include "core/policy.h"
#include "server/service/auth.h"
#include "server/service/change_feed.h"
#include "server/service/queries.h"
#include "server/service/task_state.h"
#include "server/service/types.h"
#include "server/wire/limits.h"
#include "server/wire/problem.h"

namespace a3p::server::wire {

// --- Requests (wire_parse.cc) ---

// POST .../outcomes: one outcome object or {"outcomes": [...]}.
std::optional<Problem> ParseOutcomes(std::string_view body, const Limits& limits,
                                     std::vector<StepIn>* out);
// POST .../episodes: {"episode": id, "steps": [...]}; the last step ends the episode.
std::optional<Problem> ParseEpisode(std::string_view body, const Limits& limits,
                                    std::vector<StepIn>* out);
// The JSON pointer of `field` of step i of a body ParseEpisode (`episode`) or ParseOutcomes read
// (an error's, so it may parse the body again).
std::string StepPointer(std::string_view body, bool episode, std::size_t i, std::string_view field);
// PUT .../tasks/{t}: the definition (the service stores it in its own form:
// server/service/definition_codec.h).
std::optional<Problem> ParseDefinition(std::string_view body, const Limits& limits,
                                       TaskDefinition* out);
// One NDJSON import line: a step object with "robot" and "task". On failure `identified` says
// whether the row's robot, task and episode were read all the same (then `out` has them).
std::optional<FieldError> ParseImportLine(std::string_view line, const Limits& limits,
                                          ImportRow* out, bool* identified);

// --- Answers (wire_encode.cc) ---

std::string EncodeIngest(const IngestResult& r);
std::string EncodeTable(const TaskState& t);
std::string EncodeTaskInfo(const TaskState& t);

// GET .../history: the points and events after `after` (a log id: the cursor) and at or after
// `since_ms`, at most `limit` points, with the events up to the last point given (all of the
// rest when no point is left out); next_cursor when points were left out.
struct HistoryPage {
  std::optional<std::int64_t> since_ms;
  std::int64_t after = 0;
  std::size_t limit = 1000;
};
std::string EncodeHistory(const TaskState& t, const HistoryPage& page);

// GET /v1/tasks/{task}/fleet: one row per robot with the task; `policy` when it has outcomes.
struct FleetRow {
  TaskSummary summary;
  std::optional<core::TaskModel> model;
  std::optional<core::PolicyResult> policy;  // from the model's start state at the risk asked
};
// `complete`: every row that has outcomes has its policy (false: the query budget ran out).
std::string EncodeFleet(const std::string& task, double risk, bool complete,
                        const std::vector<FleetRow>& rows, const std::optional<std::string>& next);

// One change as a Server-Sent Events frame (id "RUN.SEQ", event name, one data line).
std::string EncodeChange(const Change& c, std::string_view run);
// Listings are pages (docs/api.md, "Pages"): `next_cursor`, when set, asks for the next one.
std::string EncodeTaskList(const std::optional<std::string>& next_cursor,
                           const std::optional<std::string>& robot,
                           const std::vector<TaskSummary>& tasks);
struct RobotRow {
  std::string robot;
  std::int64_t tasks = 0, outcomes = 0;
};
std::string EncodeRobots(const std::vector<RobotRow>& page, const std::optional<std::string>& next);
// The fleet's totals over every task, and one page of its tasks.
std::string EncodeSummary(const std::vector<TaskSummary>& all, const std::vector<TaskSummary>& page,
                          const std::optional<std::string>& next);
std::string EncodeDecision(const DecisionAnswer& d);
std::string EncodePolicy(const core::TaskModel& m, double risk, const core::PolicyResult& p);
std::string EncodeRiskCurve(const core::TaskModel& m, const core::RiskCurve& c);
std::string EncodeExplore(const ExploreAnswer& a);

struct ImportAnswer {
  std::string mode;
  std::int64_t rows = 0;
  ImportResult stored;  // what the session stored (accepted, duplicates, tasks)
  std::int64_t rejected_count = 0;
  struct Rejected {
    std::int64_t line = 0;
    std::string field;
    std::string reason;
  };
  std::vector<Rejected> rejected;  // the first ones
  std::vector<std::string> ignored_columns;
};
std::string EncodeImport(const ImportAnswer& a);

// --- Tokens (wire_tokens.cc) ---

struct TokenRequest {
  std::string role;  // admin, reader or robot:ID (checked)
  std::string name;  // may be empty
};
std::optional<Problem> ParseTokenRequest(std::string_view body, const Limits& limits,
                                         TokenRequest* out);
// The token made, with its secret: the one time the secret leaves the daemon.
std::string EncodeToken(const TokenInfo& t, const std::string& secret);
std::string EncodeTokenList(const std::vector<TokenInfo>& tokens);
std::string EncodeHealth(bool ok, std::string_view what);

// --- A cluster's fleet-wide reads (wire_cluster.cc; docs/api.md) ---

// Who answered a fleet-wide read of a cluster: the answer's "cluster" member.
struct ClusterReport {
  std::string node;        // the node that answered
  std::int64_t nodes = 0;  // the nodes asked, it included
  struct Missing {
    std::string node, url, why;
  };
  std::vector<Missing> missing;            // the nodes whose tasks the answer lacks
  std::int64_t unloaded = 0;               // tasks nobody held that the read could not take in time
  std::optional<double> membership_age_s;  // since it last read who holds what; none: never
};
// `body` (an answer's JSON object) with the "cluster" member added.
void AddCluster(std::string* body, const ClusterReport& c);
// The tasks another node's answer lists under `member` ("task_list", "tasks").
StatusOr<std::vector<TaskSummary>> DecodeTaskSummaries(std::string_view body, const char* member);
// The fleet view (EncodeFleet) of this node, `own`, merged with the other nodes' (same request):
// one row per robot, the first `limit` in robot order; complete when every part is and
// `all_answered`.
// Whether `body` reads as another node's part of a fleet view (an object with its rows).
bool IsFleetPart(std::string_view body);
struct MergedFleet {
  std::string body;
  bool complete = false;
  std::size_t rows = 0;
};
MergedFleet MergeFleet(std::string_view own, const std::vector<std::string>& others,
                       std::size_t limit, bool all_answered);

// RFC 3339 (UTC, milliseconds) of a Unix time in ms.
std::string Rfc3339(std::int64_t ms);

}  // namespace a3p::server::wire
