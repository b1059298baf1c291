// a3pd: the a3p daemon. See `a3pd --help`, SPEC §7 and docs/ops.md.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "server/http_server.h"
#include "server/service.h"
#include "server/wire.h"
#include "storage/store.h"

namespace {

constexpr const char* kUsage = R"(usage: a3pd [options]

  --listen HOST:PORT   address to serve (default 127.0.0.1:7433; port 0 picks a free one)
  --db PATH            SQLite database (default ./a3p.db; created if missing)
  --config FILE        JSON settings: listen, db, threads, max_body, max_batch, durability,
                       snapshot_every, log_requests (flags and environment win over it)
  --threads N          HTTP worker threads = concurrent connections served (default 128)
  --max-body BYTES     largest JSON body (default 16777216); imports are streamed, unbounded
  --max-batch N        most outcomes or steps per request (default 10000)
  --durability MODE    normal (default): commits survive the process being killed;
                       full: they also survive power loss (fsync per group commit)
  --snapshot-every N   rows per task between table snapshots (default 100000)
  --no-request-log     do not write one JSON line per request to stderr
  --rebuild            rebuild every table from the outcome log, then serve
  --help               this text

environment: A3P_LISTEN, A3P_DB (used when the flag is not given)
)";

[[noreturn]] void Die(const std::string& why) {
  std::fprintf(stderr, "a3pd: %s\n", why.c_str());
  std::exit(2);
}

std::int64_t PositiveInt(const std::string& flag, const char* v) {
  char* end = nullptr;
  const long long x = std::strtoll(v, &end, 10);
  if (end == v || *end != '\0' || x <= 0) Die(flag + " needs a positive integer");
  return x;
}

bool SplitListen(const std::string& listen, std::string* host, int* port) {
  const auto colon = listen.rfind(':');
  if (colon == std::string::npos || colon == 0) return false;
  *host = listen.substr(0, colon);
  if (host->size() > 2 && host->front() == '[' && host->back() == ']')
    *host = host->substr(1, host->size() - 2);
  char* end = nullptr;
  const long p = std::strtol(listen.c_str() + colon + 1, &end, 10);
  if (end == listen.c_str() + colon + 1 || *end != '\0' || p < 0 || p > 65535) return false;
  *port = static_cast<int>(p);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  a3p::server::wire::Config flags, file;
  std::optional<std::string> config_path;
  bool rebuild = false;
  for (int i = 1; i < argc; ++i) {
    const std::string f = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) Die(f + " needs a value");
      return argv[++i];
    };
    if (f == "--help" || f == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (f == "--listen") {
      flags.listen = value();
    } else if (f == "--db") {
      flags.db = value();
    } else if (f == "--config") {
      config_path = value();
    } else if (f == "--threads") {
      flags.threads = PositiveInt(f, value());
    } else if (f == "--max-body") {
      flags.max_body = PositiveInt(f, value());
    } else if (f == "--max-batch") {
      flags.max_batch = PositiveInt(f, value());
    } else if (f == "--durability") {
      flags.durability = value();
    } else if (f == "--snapshot-every") {
      flags.snapshot_every = PositiveInt(f, value());
    } else if (f == "--no-request-log") {
      flags.log_requests = false;
    } else if (f == "--rebuild") {
      rebuild = true;
    } else {
      Die("unknown option " + f + " (see --help)");
    }
  }
  if (config_path) {
    std::ifstream in(*config_path);
    if (!in) Die("cannot read config file " + *config_path);
    std::stringstream buf;
    buf << in.rdbuf();
    if (auto why = a3p::server::wire::ParseConfig(buf.str(), &file))
      Die(*config_path + ": " + *why);
  }
  auto pick = [](const auto& flag, const char* env, const auto& from_file, auto fallback) {
    if (flag) return *flag;
    if (env != nullptr) {
      if (const char* e = std::getenv(env); e != nullptr && *e != '\0')
        return decltype(fallback)(e);
    }
    if (from_file) return *from_file;
    return fallback;
  };
  const std::string listen =
      pick(flags.listen, "A3P_LISTEN", file.listen, std::string("127.0.0.1:7433"));
  const std::string db = pick(flags.db, "A3P_DB", file.db, std::string("./a3p.db"));
  const std::string durability =
      pick(flags.durability, nullptr, file.durability, std::string("normal"));
  if (durability != "normal" && durability != "full") Die("--durability is normal or full");

  a3p::server::HttpOptions http;
  if (!SplitListen(listen, &http.host, &http.port))
    Die("--listen needs HOST:PORT, got '" + listen + "'");
  http.threads = static_cast<int>(pick(flags.threads, nullptr, file.threads, std::int64_t{128}));
  http.max_body = static_cast<std::size_t>(
      pick(flags.max_body, nullptr, file.max_body, std::int64_t{16 << 20}));
  http.limits.max_batch =
      static_cast<std::size_t>(pick(flags.max_batch, nullptr, file.max_batch, std::int64_t{10000}));
  http.log_requests = pick(flags.log_requests, nullptr, file.log_requests, true);

  // SIGINT and SIGTERM are taken by one thread with sigwait, so no handler runs in a worker.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  a3p::storage::StoreOptions store_options;
  store_options.durability = durability;
  auto store = a3p::storage::OpenSqliteStore(db, store_options);
  if (!store.ok()) Die("cannot open " + db + ": " + store.status().ToString());
  a3p::server::ServiceOptions service_options;
  service_options.snapshot_every =
      pick(flags.snapshot_every, nullptr, file.snapshot_every, std::int64_t{100000});
  auto service = a3p::server::Service::Open(std::move(store).value(), service_options);
  if (!service.ok()) Die("cannot load " + db + ": " + service.status().ToString());
  if (rebuild) {
    if (a3p::Status s = (*service)->Rebuild(); !s.ok()) Die("rebuild failed: " + s.ToString());
    std::fprintf(stderr, "a3pd: rebuilt every table from the outcome log\n");
  }

  a3p::server::HttpServer server(service->get(), http);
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
  std::printf("listening on %s%s%s:%d\n", v6 ? "[" : "", http.host.c_str(), v6 ? "]" : "", *port);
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
