#include "bench/storage_phases.h"

#include <httplib.h>
#include <sqlite3.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <random>
#include <utility>
#include <vector>

#include "bench/load.h"
#include "bench/pg_baseline.h"

namespace a3p::bench {
namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

// Writes a CSV of `rows` corridor rows (with report ids when `ids`).
void WriteCsv(const std::string& path, long rows, bool ids) {
  std::ofstream out(path);
  out << "robot,task,state,approach,duration" << (ids ? ",report_id" : "") << "\n";
  std::mt19937_64 rng(5);
  static const char* kStates[] = {"START", "NAV_PACKED", "TASK"};
  static const char* kApproaches[] = {"tuck", "auto", "auto"};
  char buf[160];
  for (long i = 0; i < rows; ++i) {
    const int k = static_cast<int>(i % 3);
    const double d = (k == 0   ? 20.0
                      : k == 1 ? 60.0
                               : 30.0) +
                     static_cast<double>(rng() % 1000) * 0.004;
    const int n = ids ? std::snprintf(buf, sizeof buf, "robot-%ld,corridor,%s,%s,%.3f,imp-%ld\n",
                                      i % 4, kStates[k], kApproaches[k], d, i)
                      : std::snprintf(buf, sizeof buf, "robot-%ld,corridor,%s,%s,%.3f\n", i % 4,
                                      kStates[k], kApproaches[k], d);
    out.write(buf, n);
  }
}

// Streams a file as the body of POST /v1/import.
httplib::Result PostFile(httplib::Client& cli, const std::string& path,
                         const std::string& query = "") {
  auto in = std::make_shared<std::ifstream>(path, std::ios::binary);
  const auto size = static_cast<std::size_t>(fs::file_size(path));
  return cli.Post(("/v1/import" + query).c_str(), size,
                  [in](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                    std::vector<char> buf(std::min<std::size_t>(length, 1 << 16));
                    in->seekg(static_cast<std::streamoff>(offset));
                    in->read(buf.data(), static_cast<std::streamsize>(buf.size()));
                    sink.write(buf.data(), static_cast<std::size_t>(in->gcount()));
                    return true;
                  },
                  "text/csv");
}

// Raw batched SQLite inserts of the CSV's rows into a table of the log's shape: the baseline.
double RawSqliteRowsPerSecond(const std::string& csv, const std::string& db) {
  sqlite3* h;
  sqlite3_open(db.c_str(), &h);
  sqlite3_exec(
      h,
      "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;"
      "CREATE TABLE outcomes(id INTEGER PRIMARY KEY, task_id INTEGER, state TEXT, approach TEXT,"
      " duration REAL, report_id TEXT, received_ms INTEGER);",
      nullptr, nullptr, nullptr);
  sqlite3_stmt* st;
  sqlite3_prepare_v2(h,
                     "INSERT INTO outcomes(task_id, state, approach, duration, report_id, "
                     "received_ms) VALUES(?,?,?,?,?,?)",
                     -1, &st, nullptr);
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  const auto t0 = Clock::now();
  long n = 0;
  sqlite3_exec(h, "BEGIN", nullptr, nullptr, nullptr);
  std::vector<std::string> f;
  while (std::getline(in, line)) {
    f.clear();
    std::size_t a = 0;
    for (std::size_t b; (b = line.find(',', a)) != std::string::npos; a = b + 1)
      f.push_back(line.substr(a, b - a));
    f.push_back(line.substr(a));
    sqlite3_bind_int64(st, 1, f[0].back() - '0');
    sqlite3_bind_text(st, 2, f[2].c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 3, f[3].c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_double(st, 4, std::stod(f[4]));
    if (f.size() > 5) sqlite3_bind_text(st, 5, f[5].c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(st, 6, 1);
    sqlite3_step(st);
    sqlite3_reset(st);
    if (++n % 1000 == 0) {
      sqlite3_exec(h, "COMMIT; BEGIN", nullptr, nullptr, nullptr);
    }
  }
  sqlite3_exec(h, "COMMIT", nullptr, nullptr, nullptr);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  sqlite3_finalize(st);
  sqlite3_close(h);
  return static_cast<double>(n) / s;
}

Proc SpawnA3pd(const StorageBench& b, const std::string& db, std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {(b.bin / "a3pd").string(), "--listen", "127.0.0.1:0", "--db", db,
                                   "--no-request-log"};
  args.insert(args.end(), extra.begin(), extra.end());
  return Spawn(std::move(args));
}

}  // namespace

std::string HundredOutcomes(long i) {
  std::string s = R"({"outcomes":[)";
  for (int k = 0; k < 100; ++k) {
    s += (k ? "," : "");
    s += R"({"state":"NAV_PACKED","approach":"auto","duration":)" +
         std::to_string(60.0 + ((i + k) % 97) * 0.01) + R"(,"next_state":"TASK","report_id":"b)" +
         std::to_string(i) + "-" + std::to_string(k) + "\"}";
  }
  return s + "]}";
}

std::string StorageBench::Db(const std::string& name) const {
  if (postgres.empty()) return (dir / (name + ".db")).string();
  std::string db = PgSchema(postgres, "bench_" + name);
  if (db.empty()) {  // the reason is on stderr; no figure would mean anything
    std::fprintf(stderr, "http_bench: no schema for the %s phase: stopping\n", name.c_str());
    std::exit(1);
  }
  return db;
}

void ReportIdWindowPhase(const StorageBench& b, long ids, double batch_rate) {
  // A window of whole seconds that holds ~1 M ids at the rate the growth phase ended with.
  const long window_s = std::max(1L, std::lround(1e6 / std::max(batch_rate, 1.0)));
  std::printf(
      "\nReport ids through a window: %ld ids in batches of 100, 16 conns; a3pd's RSS with "
      "--report-id-days = %ld s (~1 M ids), and with every id kept (ids sent: MB):\n",
      ids, window_s);
  // (ids sent, RSS in KiB) after each chunk of load; the log grows by what was sent.
  const auto stream = [&](const std::string& days, const std::string& db) {
    Proc p = Spawn({(b.bin / "a3pd").string(), "--listen", "127.0.0.1:0", "--db", db,
                    "--no-request-log", "--report-id-days", days});
    std::vector<std::pair<long, long>> samples;
    std::atomic<long> next{0};
    for (long sent = 0; sent < ids;) {
      const Load l = Run(p.port, 16, std::min(b.seconds, 2.0), [&](httplib::Client& c, long) {
        return c.Post("/v1/robots/pr2/tasks/window/outcomes", HundredOutcomes(next++),
                      "application/json");
      });
      if (l.requests == 0) break;  // the daemon stopped answering: the figures say so
      sent += l.requests * 100;
      samples.emplace_back(sent, RssKb(p.pid));
    }
    Stop(p);
    return samples;
  };
  const auto print = [](const char* what, const std::vector<std::pair<long, long>>& samples) {
    std::printf("  %-22s", what);
    long mark = 1'000'000;  // a figure per million ids sent, and the last
    for (std::size_t k = 0; k < samples.size(); ++k) {
      const auto [sent, rss] = samples[k];
      if (sent < mark && k + 1 < samples.size()) continue;
      std::printf(" %.1fM:%.0f", static_cast<double>(sent) / 1e6, rss / 1024.0);
      while (mark <= sent) mark += 1'000'000;
    }
    if (samples.size() >= 2) {
      const auto [s0, r0] = samples.front();
      const auto [s1, r1] = samples.back();
      std::printf("  (%+.1f MB per M ids after the first sample)",
                  static_cast<double>(r1 - r0) / 1024.0 / (static_cast<double>(s1 - s0) / 1e6));
    }
    std::printf("\n");
  };
  char days[32];
  std::snprintf(days, sizeof days, "%.9f", static_cast<double>(window_s) / 86400.0);
  print("window", stream(days, b.Db("window")));
  print("every id kept", stream("0", b.Db("all")));
}

void ImportPhase(const StorageBench& b, long rows) {
  std::printf("\nCSV import of %ld rows (report ids), streamed:\n", rows);
  const std::string csv = (b.dir / "import.csv").string();
  WriteCsv(csv, rows, true);
  // The baseline before and after a3pd's run, against their mean: on a noisy host one
  // measurement of it swung by half.
  const auto raw_once = [&](const char* name) {
    return b.postgres.empty()
               ? RawSqliteRowsPerSecond(csv, (b.dir / (std::string(name) + ".db")).string())
               : RawPgImportRowsPerSecond(b.Db(name), csv);
  };
  const double raw_before = raw_once("raw_import");
  Proc p = SpawnA3pd(b, b.Db("import"));
  httplib::Client cli("127.0.0.1", p.port);
  cli.set_read_timeout(600, 0);
  const long rss_before = PeakRssKb(p.pid);
  const auto t0 = Clock::now();
  auto r = PostFile(cli, csv);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  const long rss = PeakRssKb(p.pid);
  Stop(p);
  const double raw_after = raw_once("raw_import_after");
  const double raw = (raw_before + raw_after) / 2;
  std::printf(
      "  file %.0f MB; a3pd %s in %.2f s: %.0f rows/s; raw batched %s inserts %.0f rows/s "
      "(%.0f before, %.0f after); ratio %.0f%%\n",
      static_cast<double>(fs::file_size(csv)) / 1e6, r && r->status == 200 ? "imported" : "FAILED",
      s, rows / s, b.postgres.empty() ? "SQLite" : "libpq", raw, raw_before, raw_after,
      100.0 * (rows / s) / raw);
  std::printf("  a3pd peak RSS %.0f MB (%.0f MB before the import)\n", rss / 1024.0,
              rss_before / 1024.0);
  fs::remove(csv);
}

void StartupPhase(const StorageBench& b, long outcomes) {
  std::printf("\nStart-up with %ld logged outcomes:\n", outcomes);
  const std::string csv = (b.dir / "startup.csv").string();
  WriteCsv(csv, outcomes, false);
  const std::string db = b.Db("startup");
  Proc p = SpawnA3pd(b, db);
  httplib::Client cli("127.0.0.1", p.port);
  cli.set_read_timeout(3600, 0);
  auto r = PostFile(cli, csv);
  if (!r || r->status != 200) std::printf("  import for start-up FAILED\n");
  Stop(p);
  fs::remove(csv);
  for (int run = 0; run < 3; ++run) {
    const auto t0 = Clock::now();
    Proc q = SpawnA3pd(b, db);
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    std::printf("  run %d: listening after %.3f s (tables loaded, ready)\n", run + 1, s);
    Stop(q);
  }
}

void PostgresBatchPhase(const StorageBench& b) {
  std::printf(
      "\nPostgreSQL: batches of 100 with report ids, 16 conns, against raw libpq inserts of the "
      "same rows (100 per statement and transaction, the log's table and indexes):\n");
  for (const std::string sync : {"on", "off"}) {
    const std::string db = b.Db("sync_" + sync);
    const double raw = RawPgRowsPerSecond(db, 16, b.seconds, sync);
    // The schema's search_path and the setting in one options value.
    Proc p = SpawnA3pd(b, WithPgOption(b.postgres, "-csearch_path=bench_sync_" + sync +
                                                       " -csynchronous_commit=" + sync));
    std::atomic<long> next{0};
    const Load l = Run(p.port, 16, b.seconds, [&](httplib::Client& c, long) {
      return c.Post(("/v1/robots/pr2/tasks/sync-" + sync + "/outcomes").c_str(),
                    HundredOutcomes(next++), "application/json");
    });
    Stop(p);
    const std::string name = "a3pd, synchronous_commit " + sync;
    Row(name.c_str(), l, nullptr, "outcomes/s", 100.0);
    std::printf("    raw libpq inserts %.0f rows/s: a3pd at %.0f%% of them\n", raw,
                raw > 0 ? 100.0 * l.rate() * 100.0 / raw : 0.0);
  }
}

}  // namespace a3p::bench
