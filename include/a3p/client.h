// The a3p client library: the v1 HTTP API as typed calls, results as Status / StatusOr.
//
// Errors: a transport failure (no daemon, connection reset, timeout) is Unavailable, its message
// naming the daemon's URL; an answer of the daemon's is mapped back from its problem+json `code`
// (InvalidArgument for 400, NotFound for 404, ...), with the daemon's detail and first field error
// in the message (options.on_problem sees the whole answer).
//
// Retries: a transport failure is retried (options.retries times, with backoff) only where a
// retry cannot count anything twice: reads, and reports whose every outcome has a report id.
//
// Thread safety: a Client may be used from several threads (each call opens or reuses a
// keep-alive connection of its own thread).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "a3p/status.h"

namespace a3p::client {

struct ClientOptions {
  std::string server = "http://127.0.0.1:7433";  // http://HOST:PORT or https://HOST:PORT
  std::string token;    // bearer token (a3p_...); empty: none (a daemon without tokens)
  std::string ca_file;  // https: PEM CA bundle the server's certificate must chain to;
                        // empty: the system's. Certificates are always verified.
  // https to a loopback address only (health probes: a certificate names the daemon's public
  // host, not 127.0.0.1): the certificate is not verified. Ignored for any other host.
  bool loopback_unverified = false;
  double timeout_seconds = 10.0;
  int retries = 3;
  double backoff_seconds = 0.05;  // doubled after each retry
  // Called with every answer that is not 2xx (its status and body, problem+json): the CLI's
  // --json prints it as it is, and lists every field error the Status message sums up.
  std::function<void(int status, const std::string& body)> on_problem;
};

// A request body streamed from anywhere (a file, stdin): `read` fills at most `n` bytes of `buf`
// and returns how many, 0 at the end. With `size` the body is sent with a Content-Length (and
// progress has a total); without, chunked.
struct BodySource {
  std::function<std::size_t(char* buf, std::size_t n)> read;
  std::optional<std::uint64_t> size;
};

struct Outcome {
  std::string state;
  std::optional<std::string> approach;  // absent for a plain state (then an episode is needed)
  double duration = 0.0;
  std::optional<std::string> report_id;
  std::optional<std::string> episode;
  std::optional<std::string> next_state;
  bool end = false;
  std::optional<std::string> at;
};

struct Event {
  std::string kind, state, approach;
  double mean = 0.0;
  std::int64_t entries = 0;
};

struct IngestAck {
  std::int64_t accepted = 0;
  std::int64_t duplicates = 0;
  std::vector<Event> events;
  std::string json;  // the answer as received
};

struct Mode {
  double mean = 0, sd = 0, probability = 0;
  std::int64_t n = 0;
  bool outlier = false, tentative = false;
};

struct PairView {
  std::string approach;
  std::int64_t n = 0;
  double q = 0;
  std::vector<Mode> modes;
  std::map<std::string, double> next_states;  // "$end" for the end of the task
};

struct StateView {
  std::string state;
  std::vector<PairView> approaches;
};

struct TableView {
  std::string robot, task, profile;
  std::int64_t entries = 0, outcomes = 0;
  std::vector<StateView> states;
  std::string json;  // the answer as received
  const PairView* Find(const std::string& state, const std::string& approach) const;
};

// A 95 % interval [lo, hi] (docs/learning.md, "How sure").
struct Interval {
  double lo = 0, hi = 0;
};

struct Figures {
  double expected_time = 0, cvar = 0, var = 0, outlier_probability = 0;
  std::optional<double> deadline_probability;
  // Absent where there is none: nothing learned, or a state seen once (`unknown` says which).
  std::optional<Interval> expected_time_interval, var_interval, cvar_interval;
  std::string unknown;
  // VaR and CVaR are the model's tail beyond what was seen (docs/learning.md, "What r = 0 means").
  bool extrapolated = false;
  std::optional<double> largest_observed;
};

struct Decision {
  std::string state, approach;
  bool explored = false;
  Figures figures;
  std::vector<std::pair<std::string, Figures>> alternatives;
  std::string json;
};

struct PolicyAnswer {
  double risk = 0;
  std::string start, method;
  std::map<std::string, std::string> policy;
  Figures figures;
  std::string json;
};

struct RiskCurveAnswer {
  struct Point {
    double risk = 0;
    std::map<std::string, std::string> policy;
    Figures figures;
  };
  struct Switch {
    double risk = 0;
    std::map<std::string, std::string> from, to;
  };
  std::vector<Point> points;
  std::vector<Switch> switch_points;
  std::string json;
};

struct ExploreAnswer {
  std::string approach, greedy;
  bool explored = false;
};

// How an import is read (docs/api.md, "Import").
struct ImportOptions {
  std::string mode = "strict";  // strict: one bad row and nothing is stored; skip: left out
  // The log's origin: rows without a report id are keyed by it (a re-import counts each once);
  // empty: no keys.
  std::string source;
  std::string columns;  // CSV: the header's names for fields, "robot=robot_id,duration=secs"
};

struct ImportAnswer {
  std::int64_t rows = 0, accepted = 0, duplicates = 0, rejected_count = 0;
  std::int64_t episodes_refused = 0, episode_rows_refused = 0, unkeyed = 0;
  std::vector<std::string> ignored_columns;
  struct Rejected {
    std::int64_t line = 0;
    std::string field, reason;
  };
  std::vector<Rejected> rejected;
  std::string json;
};

// GET /v1/backup as written to a file: what the daemon said the copy holds.
struct BackupAnswer {
  std::int64_t bytes = 0;
  std::int64_t last_log_id = 0;  // the newest step in the copy's log
  std::int64_t steps = 0;        // in its log (docs/api.md, "Words")
};

class Client {
 public:
  explicit Client(ClientOptions options = {});
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  const ClientOptions& options() const { return options_; }
  // A new bearer token for the calls that follow (a robot whose token was fixed; the reports its
  // TaskMachine kept queued go with it). REQUIRES: no call in flight.
  void set_token(std::string token) { options_.token = std::move(token); }

  Status Health();
  // A consistent copy of the daemon's database (admin), written to `out` (which must not exist:
  // FailedPrecondition) through `out`.part, checked against the size the daemon announced,
  // fsynced, then renamed. `progress(received)` is called as it arrives.
  StatusOr<BackupAnswer> Backup(const std::string& out,
                                const std::function<void(std::uint64_t)>& progress = {});
  StatusOr<IngestAck> Report(const std::string& robot, const std::string& task,
                             const std::vector<Outcome>& outcomes);
  StatusOr<IngestAck> ReportEpisode(const std::string& robot, const std::string& task,
                                    const std::string& episode, const std::vector<Outcome>& steps);
  Status PutDefinition(const std::string& robot, const std::string& task,
                       const std::string& definition_json);
  // Drops the task with its whole log (DELETE /v1/robots/{r}/tasks/{t}).
  Status DeleteTask(const std::string& robot, const std::string& task);
  // Tokens (admin): makes one (the answer's JSON, with its secret, shown this once), lists
  // them (without secrets), revokes one by id.
  StatusOr<std::string> CreateToken(const std::string& role, const std::string& name);
  StatusOr<std::string> ListTokens();
  Status RevokeToken(const std::string& id);
  StatusOr<TableView> Table(const std::string& robot, const std::string& task);
  StatusOr<Decision> Decide(const std::string& robot, const std::string& task,
                            const std::string& state, double risk,
                            std::optional<double> deadline = std::nullopt);
  StatusOr<PolicyAnswer> Policy(const std::string& robot, const std::string& task, double risk,
                                std::optional<double> deadline = std::nullopt);
  StatusOr<RiskCurveAnswer> RiskCurve(const std::string& robot, const std::string& task,
                                      int steps = 21);
  // The behaviour decision (greedy on Q, or the policy at `risk`, with the exploration rule);
  // `uniforms` makes it reproducible.
  StatusOr<ExploreAnswer> Explore(const std::string& robot, const std::string& task,
                                  const std::string& state,
                                  const std::vector<std::string>& approaches,
                                  std::optional<std::pair<double, double>> uniforms = std::nullopt,
                                  std::optional<double> risk = std::nullopt);
  // Streams a CSV or NDJSON file to POST /v1/import; `progress(bytes_sent, total)`.
  // `progress(sent, total)`: total is 0 when the size is unknown.
  StatusOr<ImportAnswer> Import(
      BodySource body, const std::string& content_type, const ImportOptions& options,
      const std::function<void(std::uint64_t, std::uint64_t)>& progress = {});
  // The file at `path`; NotFound when it cannot be opened.
  StatusOr<ImportAnswer> Import(
      const std::string& path, const std::string& content_type, const ImportOptions& options,
      const std::function<void(std::uint64_t, std::uint64_t)>& progress = {});
  // Any request; the body of a 2xx answer as received (the CLI's commands).
  StatusOr<std::string> Send(const std::string& method, const std::string& path,
                             const std::string& body = "",
                             const std::string& content_type = "application/json");
  // GET of any path; the body as received (the CLI's --json).
  StatusOr<std::string> GetJson(const std::string& path_and_query);

 private:
  struct Impl;
  ClientOptions options_;
  std::unique_ptr<Impl> impl_;
};

// Percent-encodes a query value or a path segment.
std::string UrlEncode(const std::string& s);
// "/v1/robots/ROBOT/tasks/TASK" and `tail`, the ids percent-encoded.
std::string TaskPath(const std::string& robot, const std::string& task,
                     const std::string& tail = "");
// A number as a query value, with every digit a double holds (std::to_string keeps six decimals:
// a risk of 1e-7 would be sent as 0).
std::string QueryNumber(double v);

}  // namespace a3p::client
