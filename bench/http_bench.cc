// http_bench: a3pd's HTTP figures, each beside the same figure of bench/minimal_server (a
// cpp-httplib server that answers at once) and of nginx (`return 200`, an event-loop server),
// measured in the same run, alternated over rounds (client and servers share the machine).
//
//   http_bench [--seconds S] [--grow-to N] [--import-rows N] [--startup-outcomes N] [--quick]
//              [--db POSTGRES-CONNECTION-STRING] [--only batches|import]
//
// Scenarios (keep-alive clients, one thread per connection):
//   post-1       one outcome per request, 16 and 64 connections     vs minimal POST, nginx
//   open loop    posts and decisions due at a fixed rate (wrk2's way: latency from when a
//                request was due), vs the same on minimal and nginx
//   idle         the post figures again while 10,000 connections from 200 addresses sit idle
//   post-100     100 outcomes per request, each with a report id, until the log holds --grow-to
//                outcomes; outcomes/s per million logged
//   report ids   --grow-to ids streamed in batches of 100 into a daemon whose --report-id-days
//                window holds ~1 M of them at the rate just measured, and into one that keeps
//                every id: a3pd's RSS per million ids sent, side by side
//   decision     GET decision (corridor, r = 0), 16 and 64 connections  vs minimal GET
//   policy       GET policy (corridor, r = 0)
//   import       a CSV file of --import-rows rows, streamed; rows/s and a3pd's peak RSS, vs raw
//                batched inserts of the same rows (SQLite: 1000 per transaction; PostgreSQL:
//                100 per prepared statement, one transaction)
//   postgres     with --db: batches of 100 vs raw libpq inserts, synchronous_commit on and off
//   (the storage phases are bench/storage_phases.h's)
//   startup      a3pd start-up time with --startup-outcomes logged outcomes
//   tokens       decision and post with bearer tokens enforced, vs the same daemon build without
#include <httplib.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "a3p/command_line.h"
#include "bench/load.h"
#include "bench/storage_phases.h"
#include "clients/sim/sampler.h"
#include "storage/store.h"

namespace {

using namespace a3p::bench;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

std::string OneOutcome(long i) {
  return R"({"state":"NAV_PACKED","approach":"auto","duration":)" +
         std::to_string(60.0 + (i % 97) * 0.01) + R"(,"next_state":"TASK"})";
}

void FeedCorridor(int port, int episodes, const std::string& token = "") {
  const auto d = *a3p::sim::LoadDomain(a3p::sim::BundledDomainPath("corridor"));
  a3p::sim::Sampler s(d, 1);
  httplib::Client cli("127.0.0.1", port);
  if (!token.empty()) cli.set_bearer_token_auth(token.c_str());
  nlohmann::json batch = nlohmann::json::array();
  for (int e = 0; e < episodes; ++e) {
    for (const auto& st : s.Episode([&](int x) {
           return static_cast<int>(s.rng().Next() %
                                   d.states[static_cast<std::size_t>(x)].approaches.size());
         })) {
      const auto& spec = d.states[static_cast<std::size_t>(st.state)];
      nlohmann::json o = {{"state", spec.name},
                          {"approach", spec.approaches[static_cast<std::size_t>(st.approach)].name},
                          {"duration", st.draw.duration}};
      if (st.draw.next >= 0) {
        o["next_state"] = d.states[static_cast<std::size_t>(st.draw.next)].name;
      } else {
        o["end"] = true;
      }
      batch.push_back(o);
    }
    if (batch.size() >= 3000) {
      cli.Post("/v1/robots/pr2/tasks/corridor/outcomes", nlohmann::json{{"outcomes", batch}}.dump(),
               "application/json");
      batch = nlohmann::json::array();
    }
  }
  if (!batch.empty()) {
    cli.Post("/v1/robots/pr2/tasks/corridor/outcomes", nlohmann::json{{"outcomes", batch}}.dump(),
             "application/json");
  }
}

// Batches of 100 outcomes with report ids from 16 connections until a3pd's log holds `grow_to`:
// a row per chunk; the rate of the last.
double BatchGrowth(int port, long grow_to, double seconds) {
  std::printf("\nBatches of 100 outcomes with report ids, 16 conns, until the log holds %ld:\n",
              grow_to);
  std::atomic<long> next_batch{0};
  long logged = 0;
  double rate = 0;
  while (logged < grow_to) {
    const double chunk = std::min(seconds, std::max(0.5, (grow_to - logged) / 150000.0));
    const Load l = Run(port, 16, chunk, [&](httplib::Client& c, long) {
      return c.Post("/v1/robots/pr2/tasks/batch/outcomes", HundredOutcomes(next_batch++),
                    "application/json");
    });
    if (l.requests == 0) break;  // the daemon stopped answering: the rows say so
    logged += l.requests * 100;
    rate = l.rate() * 100.0;
    char name[64];
    std::snprintf(name, sizeof name, "log at %.1fM outcomes", static_cast<double>(logged) / 1e6);
    Row(name, l, nullptr, "outcomes/s", 100.0);
  }
  return rate;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 5;
  long grow_to = 10'000'000, import_rows = 1'000'000, startup_outcomes = 10'000'000;
  bool quick = false;
  std::string load_db;  // --db: PostgreSQL, or empty
  std::string only;     // --only: one phase
  CLI::App app{"http_bench: a3pd against a minimal cpp-httplib server, measured in one run",
               "http_bench"};
  app.add_option("--seconds", seconds, "seconds per load phase")->capture_default_str();
  app.add_option("--grow-to", grow_to, "outcomes the growth phase stores")->capture_default_str();
  app.add_option("--import-rows", import_rows, "rows of the import phase")->capture_default_str();
  app.add_option("--startup-outcomes", startup_outcomes,
                 "outcomes logged before the start-up phase")
      ->capture_default_str();
  app.add_flag("--quick", quick, "a short run: 2 s, 500,000 / 200,000 / 1,000,000");
  app.add_option("--db", load_db,
                 "a PostgreSQL connection string: every phase runs there, each in a schema of "
                 "its own (bench_*, made anew); default: SQLite files in a temporary folder");
  app.add_option("--only", only, "run one phase: batches (the growth phase) or import")
      ->check(CLI::IsMember({"batches", "import"}));
  a3p::ParseOrExit(app, argc, argv);
  if (quick) {  // what --quick shortens, unless given
    const auto unless_given = [&](const char* flag, auto* value, auto quick_value) {
      if (app.get_option(flag)->count() == 0) *value = quick_value;
    };
    unless_given("--seconds", &seconds, 2.0);
    unless_given("--grow-to", &grow_to, 500'000L);
    unless_given("--import-rows", &import_rows, 200'000L);
    unless_given("--startup-outcomes", &startup_outcomes, 1'000'000L);
  }
  const bool on_postgres = !load_db.empty() && a3p::storage::IsPostgres(load_db);
  if (!load_db.empty() && !on_postgres) {
    std::fprintf(stderr, "http_bench: --db takes a PostgreSQL connection string, not '%s'\n",
                 load_db.c_str());
    return 2;
  }
  const fs::path bin = fs::path(argv[0]).parent_path();
  const fs::path dir = fs::temp_directory_path() / ("a3p_bench_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const StorageBench storage{bin, dir, on_postgres ? load_db : std::string(), seconds};
  std::printf("http_bench: %u cores, %.0f s per scenario; client and servers share the machine\n",
              std::thread::hardware_concurrency(), seconds);
  if (only == "import") {
    ImportPhase(storage, import_rows);
    fs::remove_all(dir);
    return 0;
  }
  if (only == "batches") {
    Proc a3pd = Spawn({(bin / "a3pd").string(), "--listen", "127.0.0.1:0", "--db",
                       storage.Db("load"), "--no-request-log"});
    BatchGrowth(a3pd.port, grow_to, seconds);
    Stop(a3pd);
    fs::remove_all(dir);
    return 0;
  }

  Proc minimal = Spawn({(bin / "minimal_server").string()});
  Proc nginx = SpawnNginx(dir.string());
  if (nginx.pid <= 0) std::printf("(nginx not installed: its column is left out)\n");
  // Idle connections must outlive the idle phase: the header deadline is set past it.
  // A database of its own, as every phase's: a run never meets the ids of an earlier one.
  Proc a3pd = Spawn({(bin / "a3pd").string(), "--listen", "127.0.0.1:0", "--db", storage.Db("load"),
                     "--no-request-log", "--header-timeout", "600"});
  FeedCorridor(a3pd.port, 5000);
  using Request = std::function<httplib::Result(httplib::Client&, long)>;
  // Each figure in `rounds` rounds, the servers alternated within each: minimal, nginx, a3pd.
  constexpr int kRounds = 3;
  struct Trio {
    Load minimal, nginx, ours;
  };
  const auto trio = [&](int conns, const Request& base, const Request& ours) {
    std::vector<Load> m, n, o;
    for (int round = 0; round < kRounds; ++round) {
      const auto run = [&](const Proc& p, const Request& r) {
        return WithCpu(p.pid, [&] { return Run(p.port, conns, seconds / kRounds, r); });
      };
      m.push_back(run(minimal, base));
      // (nginx's work is in its worker processes, which the master's figure leaves out.)
      if (nginx.pid > 0) n.push_back(Run(nginx.port, conns, seconds / kRounds, base));
      o.push_back(run(a3pd, ours));
    }
    return Trio{Merge(m), n.empty() ? Load{} : Merge(n), Merge(o)};
  };
  const Request minimal_post = [](httplib::Client& c, long i) {
    return c.Post("/ingest", OneOutcome(i), "application/json");
  };
  const Request a3pd_post = [](httplib::Client& c, long i) {
    return c.Post("/v1/robots/pr2/tasks/load/outcomes", OneOutcome(i), "application/json");
  };
  const Request minimal_get = [](httplib::Client& c, long) { return c.Get("/query"); };
  const Request decision = [](httplib::Client& c, long) {
    return c.Get("/v1/robots/pr2/tasks/corridor/decision?state=START&risk=0");
  };
  const Request policy = [](httplib::Client& c, long) {
    return c.Get("/v1/robots/pr2/tasks/corridor/policy?risk=0");
  };
  const Load* with_nginx = nullptr;
  Trio post16;
  double batch_rate = 0;  // outcomes/s at the end of the growth phase

  std::printf("\nIngestion (POST, keep-alive; %d rounds, the range of their rates in brackets):\n",
              kRounds);
  for (int conns : {16, 64}) {
    const Trio t = trio(conns, minimal_post, a3pd_post);
    if (conns == 16) post16 = t;
    with_nginx = nginx.pid > 0 ? &t.nginx : nullptr;
    char name[64];
    std::snprintf(name, sizeof name, "minimal POST, %d conns", conns);
    Row(name, t.minimal, nullptr);
    if (with_nginx) {
      std::snprintf(name, sizeof name, "nginx POST, %d conns", conns);
      Row(name, t.nginx, nullptr);
    }
    std::snprintf(name, sizeof name, "a3pd 1 outcome/request, %d conns", conns);
    Row(name, t.ours, &t.minimal, "req/s", 1.0, with_nginx);
  }

  std::printf("\nQueries (GET, keep-alive, corridor table):\n");
  for (int conns : {16, 64}) {
    const Trio dec = trio(conns, minimal_get, decision);
    const Trio pol = trio(conns, minimal_get, policy);
    with_nginx = nginx.pid > 0 ? &dec.nginx : nullptr;
    char name[64];
    std::snprintf(name, sizeof name, "minimal GET, %d conns", conns);
    Row(name, dec.minimal, nullptr);
    if (with_nginx) {
      std::snprintf(name, sizeof name, "nginx GET, %d conns", conns);
      Row(name, dec.nginx, nullptr);
    }
    std::snprintf(name, sizeof name, "a3pd decision, %d conns", conns);
    Row(name, dec.ours, &dec.minimal, "req/s", 1.0, with_nginx);
    std::snprintf(name, sizeof name, "a3pd policy, %d conns", conns);
    Row(name, pol.ours, &pol.minimal, "req/s", 1.0, nginx.pid > 0 ? &pol.nginx : nullptr);
  }

  // A rate every server here sustains (a3pd's closed-loop figure is over twice it), so that the
  // latencies are the servers' own, not a queue's.
  constexpr double kRate = 5000;
  std::printf("\nOpen loop: %.0f requests/s due, 16 conns, latency from when each was due:\n",
              kRate);
  const auto open_row = [&](const char* what, const Request& base, const Request& ours) {
    const Load m = RunOpen(minimal.port, 16, kRate, seconds, base);
    const Load n = nginx.pid > 0 ? RunOpen(nginx.port, 16, kRate, seconds, base) : Load{};
    const Load o = RunOpen(a3pd.port, 16, kRate, seconds, ours);
    char name[64];
    std::snprintf(name, sizeof name, "minimal, %s", what);
    Row(name, m, nullptr);
    if (nginx.pid > 0) {
      std::snprintf(name, sizeof name, "nginx, %s", what);
      Row(name, n, nullptr);
    }
    std::snprintf(name, sizeof name, "a3pd, %s", what);
    Row(name, o, &m, "req/s", 1.0, nginx.pid > 0 ? &n : nullptr);
  };
  open_row("posts", minimal_post, a3pd_post);
  open_row("decisions", minimal_get, decision);

  {
    constexpr int kIdle = 10000;
    IdleConnections idle(a3pd.port, kIdle, 50);
    std::printf("\nWith %d idle connections from %d addresses held open on a3pd:\n", idle.open(),
                (idle.open() + 49) / 50);
    const Load o = Run(a3pd.port, 16, seconds, a3pd_post);
    Row("a3pd 1 outcome/request, 16 conns", o, &post16.minimal, "req/s", 1.0,
        nginx.pid > 0 ? &post16.nginx : nullptr);
    const Load oo = RunOpen(a3pd.port, 16, kRate, seconds, a3pd_post);
    Row("a3pd open loop, posts", oo, nullptr);
    std::printf("  (ratios against the figures without idle connections above)\n");
  }

  {
    // Same build, same machine, alternated: the token check (a SHA-256 and a hash lookup per
    // request) is the only difference.
    std::printf("\nTokens (16 conns; the ratio is with tokens enforced to without):\n");
    const std::string token = "bench-admin-token-0123456789abcdefghijklmnopq";
    std::FILE* f = std::fopen((dir / "admin.token").c_str(), "w");
    std::fprintf(f, "%s\n", token.c_str());
    std::fclose(f);
    Proc secured =
        Spawn({(bin / "a3pd").string(), "--listen", "127.0.0.1:0", "--db", storage.Db("secured"),
               "--no-request-log", "--admin-token-file", (dir / "admin.token").string()});
    FeedCorridor(secured.port, 5000, token);
    const auto decision = [](httplib::Client& c, long) {
      return c.Get("/v1/robots/pr2/tasks/corridor/decision?state=START&risk=0");
    };
    const auto post = [](httplib::Client& c, long i) {
      return c.Post("/v1/robots/pr2/tasks/tokens/outcomes", OneOutcome(i), "application/json");
    };
    for (const auto& [what, request] :
         {std::make_pair("decision",
                         std::function<httplib::Result(httplib::Client&, long)>(decision)),
          std::make_pair("post", std::function<httplib::Result(httplib::Client&, long)>(post))}) {
      double off_rate = 0, on_rate = 0, off_p99 = 0, on_p99 = 0;
      long errors = 0;
      for (int round = 0; round < 2; ++round) {  // off, on, off, on
        const Load off = Run(a3pd.port, 16, seconds / 2, request);
        const Load on = Run(secured.port, 16, seconds / 2, request, token);
        off_rate += off.rate() / 2;
        on_rate += on.rate() / 2;
        off_p99 = std::max(off_p99, off.p99_ms);
        on_p99 = std::max(on_p99, on.p99_ms);
        errors += off.errors + on.errors;
      }
      std::printf("  %-9s without %8.0f/s p99 %.2f ms | with %8.0f/s p99 %.2f ms | ratio %.3f%s\n",
                  what, off_rate, off_p99, on_rate, on_p99, on_rate / off_rate,
                  errors ? "  (ERRORS)" : "");
    }
    Stop(secured);
  }

  batch_rate = BatchGrowth(a3pd.port, grow_to, seconds);
  Stop(a3pd);

  if (on_postgres) PostgresBatchPhase(storage);
  ReportIdWindowPhase(storage, grow_to, batch_rate);
  Stop(minimal);
  if (nginx.pid > 0) Stop(nginx);

  ImportPhase(storage, import_rows);
  StartupPhase(storage, startup_outcomes);
  fs::remove_all(dir);
  return 0;
}
