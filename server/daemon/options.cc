#include "server/daemon/options.h"

#include <CLI/CLI.hpp>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "a3p/command_line.h"

namespace a3p::server {
namespace {

[[noreturn]] void Die(const std::string& why) {
  std::fprintf(stderr, "a3pd: %s\n", why.c_str());
  std::exit(kUsageExit);
}

// A number > 0 (>= 0 with `zero`), refused in words (CLI11's own range check prints DBL_MAX).
CLI::Validator Number(bool zero) {
  return CLI::Validator(
      [zero](std::string& v) -> std::string {
        char* end = nullptr;
        const double d = std::strtod(v.c_str(), &end);
        if (end == v.c_str() || *end != '\0' || !(zero ? d >= 0 : d > 0)) {
          return std::string("must be a number ") + (zero ? ">= 0" : "> 0") + ", got '" + v + "'";
        }
        return {};
      },
      zero ? "NONNEGATIVE" : "POSITIVE");
}
const CLI::Validator kPositive = Number(false);
const CLI::Validator kNonNegative = Number(true);

// The command line over the settings' own defaults; returns the option of each config key.
std::map<std::string, CLI::Option*> Options(CLI::App& app, DaemonSettings& s) {
  std::map<std::string, CLI::Option*> by_key;
  by_key["listen"] =
      app.add_option("--listen", s.listen, "address to serve; port 0 picks a free one")
          ->capture_default_str();
  by_key["db"] =
      app.add_option("--db", s.db,
                     "SQLite database file (created if missing), or a PostgreSQL connection string "
                     "(postgresql://…, docs/ops.md \"Storage engines\")")
          ->capture_default_str();
  app.add_option("--config", s.config,
                 "JSON settings: the long flags' names with _ for - (flags and environment "
                 "win over it)");
  TransportOptions& t = s.http.transport;
  by_key["threads"] = app.add_option("--threads", t.threads, "HTTP workers kept")
                          ->check(kPositive)
                          ->capture_default_str();
  by_key["max_workers"] =
      app.add_option("--max-workers", t.max_workers,
                     "HTTP workers at most, one per request being served (beyond: 503 at once)")
          ->check(kPositive)
          ->capture_default_str();
  by_key["max_connections"] =
      app.add_option("--max-connections", t.max_connections,
                     "open connections at most, idle ones included (beyond: the longest silent "
                     "one is closed, else 503 at once)")
          ->check(kPositive)
          ->capture_default_str();
  by_key["max_connections_per_client"] =
      app.add_option("--max-connections-per-client", t.max_per_client,
                     "open connections per client address (beyond: 429 at once); 0: no cap, "
                     "for a daemon behind a proxy")
          ->check(kNonNegative)
          ->capture_default_str();
  by_key["header_timeout"] =
      app.add_option("--header-timeout", t.header_timeout,
                     "seconds from a request's first byte to the end of its headers (408)")
          ->check(kPositive)
          ->capture_default_str();
  by_key["body_timeout"] =
      app.add_option("--body-timeout", t.body_timeout,
                     "seconds from the headers to the end of the body and the answer")
          ->check(kPositive)
          ->capture_default_str();
  by_key["query_budget"] =
      app.add_option("--query-budget", s.http.query_budget,
                     "seconds a policy, decision or risk-curve query may compute (then 503)")
          ->check(kPositive)
          ->capture_default_str();
  by_key["tls_cert"] =
      app.add_option("--tls-cert", t.tls_cert, "PEM certificate chain: serve HTTPS");
  by_key["tls_key"] = app.add_option("--tls-key", t.tls_key, "PEM private key of --tls-cert");
  by_key["max_body"] =
      app.add_option("--max-body", s.http.limits.max_body,
                     "largest JSON body in bytes (imports are streamed, unbounded)")
          ->check(kPositive)
          ->capture_default_str();
  by_key["max_batch"] =
      app.add_option("--max-batch", s.http.limits.max_batch, "most outcomes or steps per request")
          ->check(kPositive)
          ->capture_default_str();
  by_key["metrics_tasks"] =
      app.add_option("--metrics-tasks", s.http.limits.metrics_tasks,
                     "tasks with series of their own in /metrics, most outcomes first (0: none)")
          ->capture_default_str();
  by_key["max_event_streams"] =
      app.add_option("--max-event-streams", s.http.limits.max_event_streams,
                     "open GET /v1/events streams at most (more: 503)")
          ->check(kPositive)
          ->capture_default_str();
  by_key["cors_origin"] =
      app.add_option("--cors-origin", s.http.cors_origins,
                     "an origin whose pages may call the API (repeat for more; * for any): "
                     "CORS headers and preflights answered for it")
          ->delimiter(',');
  by_key["durability"] =
      app.add_option("--durability", s.store.durability,
                     "normal: commits survive the process being killed; full: also power loss "
                     "(fsync per group commit)")
          ->check(CLI::IsMember({"normal", "full"}))
          ->capture_default_str();
  by_key["node"] = app.add_option("--node", s.node,
                                  "this node's name in a cluster of a3pd on one PostgreSQL "
                                  "database (the same after a restart); empty: a daemon alone");
  by_key["node_url"] = app.add_option(
      "--node-url", s.node_url,
      "where the other nodes reach this one (http://HOST:PORT); default: --listen's, once bound");
  by_key["lease_ms"] =
      app.add_option("--lease-ms", s.lease_ms,
                     "milliseconds a node's task lease lasts unrenewed: how long a dead node's "
                     "tasks wait for another node")
          ->check(CLI::Range(kMinLeaseMs, kMaxLeaseMs))
          ->capture_default_str();
  by_key["cache_mb"] =
      app.add_option("--cache-mb", s.store.cache_mb,
                     "megabytes of SQLite's page cache, resident from the start (16 more for the "
                     "connections beside it): less memory, slower imports and batches")
          ->check(CLI::Range(std::int64_t{1}, kMaxCacheMb))
          ->capture_default_str();
  by_key["snapshot_every"] = app.add_option("--snapshot-every", s.service.snapshot_every,
                                            "rows per task between table snapshots")
                                 ->check(kPositive)
                                 ->capture_default_str();
  by_key["report_id_days"] =
      app.add_option_function<double>(
             "--report-id-days",
             [&s](double days) { s.service.report_id_window_s = DaysInSeconds(days); },
             "days a report id is remembered at least (a resend within them counts once); "
             "0: for ever (memory then grows with the log)")
          ->check(CLI::Range(0.0, kMaxDays))
          ->default_str("30");
  by_key["log_retention"] =
      app.add_option_function<double>(
             "--log-retention",
             [&s](double days) { s.service.log_retention_s = DaysInSeconds(days); },
             "days after which outcomes a snapshot covers are dropped from the log (rebuilds "
             "then start from the snapshot); 0: keep the whole log")
          ->check(CLI::Range(0.0, kMaxDays))
          ->default_str("0");
  by_key["max_tasks_per_robot"] =
      app.add_option("--max-tasks-per-robot", s.service.max_tasks_per_robot,
                     "tasks one robot may have (a write creating one more: 409)")
          ->check(kPositive)
          ->capture_default_str();
  by_key["max_states_per_task"] =
      app.add_option("--max-states-per-task", s.service.max_states_per_task,
                     "states one task may have (a write adding more: 409)")
          ->check(kPositive)
          ->capture_default_str();
  by_key["log_requests"] = app.add_flag_function(
      "--no-request-log", [&s](std::int64_t n) { s.http.log_requests = n <= 0; },
      "do not write one JSON line per request to stderr");
  by_key["address_file"] = app.add_option(
      "--address-file", s.address_file,
      "once listening, write the URL to reach this daemon on (loopback for 0.0.0.0) to FILE, "
      "for health probes (`a3p health`) and scripts");
  app.add_flag("--rebuild", s.rebuild, "rebuild every table from the outcome log, then serve");
  app.add_option("--restore", s.restore,
                 "make --db a copy of the backup FILE (`a3p backup`), then exit; --db must not "
                 "exist");
  by_key["admin_token_file"] =
      app.add_option("--admin-token-file", s.admin_token_file,
                     "adopt the token in FILE (>= 32 characters) as an admin token");
  by_key["token_file"] =
      app.add_option("--token-file", s.token_files,
                     "ROLE=FILE: adopt the token in FILE with ROLE (reader, robot:ID, admin); "
                     "repeatable")
          ->delimiter(',');
  app.add_flag("--new-admin-token", s.new_admin_token,
               "make an admin token and print it once on stdout");
  by_key["insecure_no_auth"] = app.add_flag(
      "--insecure-no-auth", s.insecure_no_auth,
      "never ask for tokens, even off loopback (anyone who reaches the port may write)");
  return by_key;
}

// A3P_ and the long name in capitals, `-` as `_`.
std::string EnvName(const std::string& flag) {
  std::string env = "A3P_";
  for (const char c : flag) env += c == '-' ? '_' : static_cast<char>(std::toupper(c));
  return env;
}

}  // namespace

DaemonSettings ParseSettings(int argc, char** argv) {
  DaemonSettings s;
  CLI::App app{"a3pd: the a3p daemon (docs/ops.md; every option also as A3P_NAME)", "a3pd"};
  const std::map<std::string, CLI::Option*> by_key = Options(app, s);
  for (CLI::Option* o : app.get_options()) {
    if (o->get_lnames().empty() || o->get_lnames().front() == "help") continue;
    o->envname(EnvName(o->get_lnames().front()));
  }
  ParseOrExit(app, argc, argv);
  if (s.config) {
    std::ifstream in(*s.config);
    if (!in) Die("cannot read config file " + *s.config);
    std::stringstream buf;
    buf << in.rdbuf();
    auto given = [&](std::string_view key) {
      const auto it = by_key.find(std::string(key));
      return it != by_key.end() && it->second->count() > 0;
    };
    if (auto why = ApplyConfigFile(buf.str(), given, &s)) Die(*s.config + ": " + *why);
  }
  if (auto why = CheckSettings(s)) Die(*why);
  (void)SplitListen(s.listen, &s.http.host, &s.http.port);
  s.service.database = s.db;
  return s;
}

}  // namespace a3p::server
