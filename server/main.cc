// a3pd: the a3p daemon. `a3pd --help` lists the options with their defaults (server/config.h
// defines them); docs/ops.md explains them.
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "a3p/command_line.h"
#include "server/auth.h"
#include "server/config.h"
#include "server/http_server.h"
#include "server/service.h"
#include "storage/store.h"
#include "storage/token_store.h"

namespace {

using a3p::server::DaemonSettings;

[[noreturn]] void Die(const std::string& why) {
  std::fprintf(stderr, "a3pd: %s\n", why.c_str());
  std::exit(a3p::kUsageExit);
}

// The command line over the settings' own defaults; returns the option of each config key.
std::map<std::string, CLI::Option*> Options(CLI::App& app, DaemonSettings& s) {
  std::map<std::string, CLI::Option*> by_key;
  by_key["listen"] =
      app.add_option("--listen", s.listen, "address to serve; port 0 picks a free one")
          ->envname("A3P_LISTEN")
          ->capture_default_str();
  by_key["db"] = app.add_option("--db", s.db, "SQLite database (created if missing)")
                     ->envname("A3P_DB")
                     ->capture_default_str();
  app.add_option("--config", s.config,
                 "JSON settings: the long flags' names with _ for - (flags and environment "
                 "win over it)");
  a3p::server::TransportOptions& t = s.http.transport;
  by_key["threads"] = app.add_option("--threads", t.threads, "HTTP workers kept")
                          ->check(CLI::PositiveNumber)
                          ->capture_default_str();
  by_key["max_connections"] =
      app.add_option("--max-connections", t.max_connections,
                     "open connections at most (the pool grows to it; beyond: 503 at once)")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
  by_key["max_connections_per_client"] =
      app.add_option("--max-connections-per-client", t.max_per_client,
                     "open connections per client address (beyond: 429 at once); 0: no cap, "
                     "for a daemon behind a proxy")
          ->check(CLI::NonNegativeNumber)
          ->capture_default_str();
  by_key["header_timeout"] =
      app.add_option("--header-timeout", t.header_timeout,
                     "seconds from a request's first byte to the end of its headers (408)")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
  by_key["body_timeout"] =
      app.add_option("--body-timeout", t.body_timeout,
                     "seconds from the headers to the end of the body and the answer")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
  by_key["query_budget"] =
      app.add_option("--query-budget", s.http.query_budget,
                     "seconds a policy, decision or risk-curve query may compute (then 503)")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
  by_key["tls_cert"] =
      app.add_option("--tls-cert", t.tls_cert, "PEM certificate chain: serve HTTPS")
          ->envname("A3P_TLS_CERT")
          ->check(CLI::ExistingFile);
  by_key["tls_key"] = app.add_option("--tls-key", t.tls_key, "PEM private key of --tls-cert")
                          ->envname("A3P_TLS_KEY")
                          ->check(CLI::ExistingFile);
  by_key["max_body"] =
      app.add_option("--max-body", s.http.limits.max_body,
                     "largest JSON body in bytes (imports are streamed, unbounded)")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
  by_key["max_batch"] =
      app.add_option("--max-batch", s.http.limits.max_batch, "most outcomes or steps per request")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
  by_key["metrics_tasks"] =
      app.add_option("--metrics-tasks", s.http.limits.metrics_tasks,
                     "tasks with series of their own in /metrics, most outcomes first (0: none)")
          ->envname("A3P_METRICS_TASKS")
          ->capture_default_str();
  by_key["max_event_streams"] =
      app.add_option("--max-event-streams", s.http.limits.max_event_streams,
                     "open GET /v1/events streams at most (more: 503)")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
  by_key["cors_origin"] =
      app.add_option("--cors-origin", s.http.cors_origins,
                     "an origin whose pages may call the API (repeat for more; * for any): "
                     "CORS headers and preflights answered for it")
          ->envname("A3P_CORS_ORIGIN")
          ->delimiter(',');
  by_key["durability"] =
      app.add_option("--durability", s.store.durability,
                     "normal: commits survive the process being killed; full: also power loss "
                     "(fsync per group commit)")
          ->check(CLI::IsMember({"normal", "full"}))
          ->capture_default_str();
  by_key["snapshot_every"] = app.add_option("--snapshot-every", s.service.snapshot_every,
                                            "rows per task between table snapshots")
                                 ->check(CLI::PositiveNumber)
                                 ->capture_default_str();
  by_key["max_tasks_per_robot"] =
      app.add_option("--max-tasks-per-robot", s.service.max_tasks_per_robot,
                     "tasks one robot may have (a write creating one more: 409)")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
  by_key["max_states_per_task"] =
      app.add_option("--max-states-per-task", s.service.max_states_per_task,
                     "states one task may have (a write adding more: 409)")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
  by_key["log_requests"] = app.add_flag_function(
      "--no-request-log", [&s](std::int64_t) { s.http.log_requests = false; },
      "do not write one JSON line per request to stderr");
  app.add_flag("--rebuild", s.rebuild, "rebuild every table from the outcome log, then serve");
  app.add_option("--admin-token-file", s.admin_token_file,
                 "adopt the token in FILE (>= 32 characters) as an admin token")
      ->envname("A3P_ADMIN_TOKEN_FILE")
      ->check(CLI::ExistingFile);
  app.add_flag("--new-admin-token", s.new_admin_token,
               "make an admin token and print it once on stdout");
  app.add_flag("--insecure-no-auth", s.insecure_no_auth,
               "never ask for tokens, even off loopback (anyone who reaches the port may write)");
  return by_key;
}

DaemonSettings Settings(int argc, char** argv) {
  DaemonSettings s;
  CLI::App app{"a3pd: the a3p daemon (docs/ops.md)", "a3pd"};
  const std::map<std::string, CLI::Option*> by_key = Options(app, s);
  a3p::ParseOrExit(app, argc, argv);
  if (s.config) {
    std::ifstream in(*s.config);
    if (!in) Die("cannot read config file " + *s.config);
    std::stringstream buf;
    buf << in.rdbuf();
    auto given = [&](std::string_view key) {
      const auto it = by_key.find(std::string(key));
      return it != by_key.end() && it->second->count() > 0;
    };
    if (auto why = a3p::server::ApplyConfigFile(buf.str(), given, &s)) Die(*s.config + ": " + *why);
  }
  if (auto why = a3p::server::CheckSettings(s)) Die(*why);
  (void)a3p::server::SplitListen(s.listen, &s.http.host, &s.http.port);
  return s;
}

// The token registry, with the adopted admin token when one is given.
std::unique_ptr<a3p::server::Auth> Tokens(const DaemonSettings& s) {
  std::unique_ptr<a3p::storage::TokenStore> store;
  if (!s.insecure_no_auth) {
    auto opened = a3p::storage::TokenStore::Open(s.db);
    if (!opened.ok()) Die("cannot open the tokens of " + s.db + ": " + opened.status().ToString());
    store = std::move(opened).value();
  }
  auto auth = a3p::server::Auth::Open(std::move(store));
  if (!auth.ok()) Die("cannot load the tokens of " + s.db + ": " + auth.status().ToString());
  if (s.admin_token_file) {
    std::ifstream in(*s.admin_token_file);
    std::string secret;
    std::getline(in, secret);
    while (!secret.empty() && (secret.back() == '\r' || secret.back() == ' ')) secret.pop_back();
    if (a3p::Status st = (*auth)->Adopt(secret, "admin", "from --admin-token-file"); !st.ok())
      Die(*s.admin_token_file + ": " + st.message());
  }
  return std::move(auth).value();
}

}  // namespace

int main(int argc, char** argv) {
  DaemonSettings settings = Settings(argc, argv);

  // SIGINT and SIGTERM are taken by one thread with sigwait, so no handler runs in a worker.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  auto store = a3p::storage::OpenSqliteStore(settings.db, settings.store);
  if (!store.ok()) Die("cannot open " + settings.db + ": " + store.status().ToString());
  auto service = a3p::server::Service::Open(std::move(store).value(), settings.service);
  if (!service.ok()) Die("cannot load " + settings.db + ": " + service.status().ToString());
  if (settings.rebuild) {
    if (a3p::Status s = (*service)->Rebuild(); !s.ok()) Die("rebuild failed: " + s.ToString());
    std::fprintf(stderr, "a3pd: rebuilt every table from the outcome log\n");
  }

  std::unique_ptr<a3p::server::Auth> auth = Tokens(settings);
  std::string new_token;
  if (settings.new_admin_token) {
    auto made = auth->Create("admin", "made by --new-admin-token");
    if (!made.ok()) Die("cannot make an admin token: " + made.status().ToString());
    new_token = made->second;
  }
  const a3p::server::HttpOptions& http = settings.http;
  if (!a3p::server::IsLoopback(http.host) && !settings.insecure_no_auth && !auth->enforced()) {
    Die("refusing to serve " + settings.listen +
        " with no token: anyone who reaches it could write. Give --new-admin-token or "
        "--admin-token-file FILE (docs/ops.md, \"Securing a3pd\"), or --insecure-no-auth");
  }
  a3p::server::HttpServer server(service->get(), http, auth.get());
  const a3p::StatusOr<int> port = server.Bind();
  if (!port.ok()) Die(port.status().ToString());
  std::atomic<bool> stopped{false};
  std::thread waiter([&] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    // A signal can come before Run() has started listening, when Stop() has nothing to stop yet:
    // ask again until Run() returns.
    while (!stopped.load()) {
      server.Stop();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  const bool v6 = http.host.find(':') != std::string::npos;  // printed as [::1]:PORT
  std::printf("listening on %s%s%s:%d%s\n", v6 ? "[" : "", http.host.c_str(), v6 ? "]" : "", *port,
              server.tls() ? " (https)" : "");
  // On stdout, not in the log (stderr): shown this once.
  if (!new_token.empty()) std::printf("admin token (shown once, keep it): %s\n", new_token.c_str());
  std::fflush(stdout);
  const a3p::Status run = server.Run();
  stopped = true;
  // Run returned: either a signal stopped it, or the listener failed (then wake the waiter).
  if (run.ok()) {
    waiter.join();
  } else {
    pthread_kill(waiter.native_handle(), SIGTERM);
    waiter.join();
  }
  service->reset();  // drains the writer, writes snapshots, closes the database
  if (!run.ok()) Die(run.ToString());
  return 0;
}
