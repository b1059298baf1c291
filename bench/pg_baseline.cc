#include "bench/pg_baseline.h"

#include <libpq-fe.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <thread>
#include <vector>

namespace a3p::bench {
namespace {

bool Exec(PGconn* c, const std::string& sql) {
  PGresult* r = PQexec(c, sql.c_str());
  const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK || PQresultStatus(r) == PGRES_TUPLES_OK;
  if (!ok) std::fprintf(stderr, "pg baseline: %s", PQerrorMessage(c));
  PQclear(r);
  return ok;
}

// The log's shape and indexes (storage/pg_migrations.h), as the table `name`.
bool CreateLogTable(PGconn* c, const std::string& name) {
  return Exec(c, "SET client_min_messages = warning; DROP TABLE IF EXISTS " + name +
                     "; CREATE TABLE " + name +
                     "(id BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY, task_id BIGINT, "
                     "state TEXT, approach TEXT, duration DOUBLE PRECISION, next_state TEXT, "
                     "is_end BOOLEAN, report_id TEXT, received_ms BIGINT); "
                     "CREATE INDEX ON " +
                     name + "(task_id, id); CREATE UNIQUE INDEX ON " + name +
                     "(task_id, report_id COLLATE \"C\") WHERE report_id IS NOT NULL");
}

constexpr int kColumns = 6;  // task_id, state, approach, duration, next_state, report_id

// An INSERT of n rows into `table` (kColumns parameters each; is_end and received_ms fixed), with
// a3pd's conflict clause and RETURNING.
std::string InsertSql(const std::string& table, std::size_t n) {
  std::string sql = "INSERT INTO " + table +
                    "(task_id, state, approach, duration, next_state, report_id, is_end, "
                    "received_ms) VALUES";
  for (std::size_t i = 0; i < n; ++i) {
    sql += i ? ",(" : "(";
    for (std::size_t k = 1; k <= kColumns; ++k) {
      sql += (k > 1 ? ",$" : "$") + std::to_string(i * kColumns + k);
    }
    sql += ",false,1)";
  }
  return sql + " ON CONFLICT DO NOTHING RETURNING id, task_id, report_id";
}

using Row = std::array<std::string, kColumns>;  // "" for next_state: NULL

// Inserts `rows` with the statement prepared as `name` when they are a full batch of it, else
// with a one-off statement; false (the reason on stderr) on failure.
bool InsertRows(PGconn* c, const std::string& table, const char* name, std::size_t batch,
                const std::vector<Row>& rows) {
  std::vector<const char*> values;
  for (const Row& row : rows) {
    for (std::size_t k = 0; k < kColumns; ++k) {
      values.push_back(k == 4 && row[k].empty() ? nullptr : row[k].c_str());
    }
  }
  const int n = static_cast<int>(values.size());
  PGresult* r = rows.size() == batch
                    ? PQexecPrepared(c, name, n, values.data(), nullptr, nullptr, 0)
                    : PQexecParams(c, InsertSql(table, rows.size()).c_str(), n, nullptr,
                                   values.data(), nullptr, nullptr, 0);
  const bool ok = PQresultStatus(r) == PGRES_TUPLES_OK;
  if (!ok) std::fprintf(stderr, "pg baseline: %s", PQerrorMessage(c));
  PQclear(r);
  return ok;
}

bool Prepare(PGconn* c, const char* name, const std::string& table, std::size_t batch) {
  PGresult* r = PQprepare(c, name, InsertSql(table, batch).c_str(), 0, nullptr);
  const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
  if (!ok) std::fprintf(stderr, "pg baseline: %s", PQerrorMessage(c));
  PQclear(r);
  return ok;
}

}  // namespace

double RawPgRowsPerSecond(const std::string& conninfo, int conns, double seconds,
                          const std::string& synchronous_commit) {
  {
    PGconn* c = PQconnectdb(conninfo.c_str());
    const bool ok = PQstatus(c) == CONNECTION_OK && CreateLogTable(c, "bench_raw");
    if (!ok) std::fprintf(stderr, "pg baseline: %s", PQerrorMessage(c));
    PQfinish(c);
    if (!ok) return -1;
  }
  constexpr std::size_t kBatch = 100;
  std::atomic<long> rows{0};
  std::atomic<bool> failed{false};
  const auto t0 = std::chrono::steady_clock::now();
  const auto until = t0 + std::chrono::duration<double>(seconds);
  std::vector<std::thread> ts;
  for (int t = 0; t < conns; ++t) {
    ts.emplace_back([&, t] {
      PGconn* c = PQconnectdb(conninfo.c_str());
      if (PQstatus(c) != CONNECTION_OK ||
          !Exec(c, "SET synchronous_commit = " + synchronous_commit) ||
          !Prepare(c, "batch", "bench_raw", kBatch)) {
        failed = true;
        PQfinish(c);
        return;
      }
      std::vector<Row> batch(kBatch);
      for (long b = 0; std::chrono::steady_clock::now() < until; ++b) {
        for (std::size_t k = 0; k < kBatch; ++k) {
          batch[k] = {
              "1",    "NAV_PACKED",
              "auto", std::to_string(60.0 + static_cast<double>(k) * 0.01),
              "TASK", "r" + std::to_string(t) + "-" + std::to_string(b) + "-" + std::to_string(k)};
        }
        if (!InsertRows(c, "bench_raw", "batch", kBatch, batch)) {  // one transaction each
          failed = true;
          break;
        }
        rows += static_cast<long>(kBatch);
      }
      PQfinish(c);
    });
  }
  for (std::thread& th : ts) th.join();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return failed ? -1 : static_cast<double>(rows.load()) / s;
}

double RawPgImportRowsPerSecond(const std::string& conninfo, const std::string& csv) {
  constexpr std::size_t kBatch = 100;
  PGconn* c = PQconnectdb(conninfo.c_str());
  if (PQstatus(c) != CONNECTION_OK || !CreateLogTable(c, "bench_import") ||
      !Prepare(c, "batch", "bench_import", kBatch)) {
    PQfinish(c);
    return -1;
  }
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);  // the header
  std::vector<Row> rows;
  const auto t0 = std::chrono::steady_clock::now();
  long n = 0;
  bool ok = Exec(c, "BEGIN");
  while (ok && std::getline(in, line)) {
    std::vector<std::string> f;  // robot,task,state,approach,duration,report_id
    std::size_t a = 0;
    for (std::size_t b; (b = line.find(',', a)) != std::string::npos; a = b + 1)
      f.push_back(line.substr(a, b - a));
    f.push_back(line.substr(a));
    if (f.size() < 6) continue;  // not a row of http_bench's CSV with ids
    // The task id stands for the robot's task: the robot name's last digit, as SQLite's does.
    rows.push_back({std::to_string(f[0].back() - '0'), f[2], f[3], f[4], "", f[5]});
    ++n;
    if (rows.size() == kBatch) {
      ok = InsertRows(c, "bench_import", "batch", kBatch, rows);
      rows.clear();
    }
  }
  ok = ok && (rows.empty() || InsertRows(c, "bench_import", "batch", kBatch, rows)) &&
       Exec(c, "COMMIT");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  PQfinish(c);
  return ok ? static_cast<double>(n) / s : -1;
}

std::string WithPgOption(const std::string& conninfo, const std::string& option) {
  const bool uri = conninfo.rfind("postgres", 0) == 0 && conninfo.find("://") != std::string::npos;
  if (!uri) return conninfo + " options='" + option + "'";
  std::string escaped;  // a URI's query: '=' and ' ' percent-encoded
  for (const char ch : option) {
    escaped += ch == '=' ? std::string("%3D") : ch == ' ' ? std::string("%20") : std::string(1, ch);
  }
  return conninfo + (conninfo.find('?') == std::string::npos ? "?" : "&") + "options=" + escaped;
}

std::string PgSchema(const std::string& conninfo, const std::string& name) {
  PGconn* c = PQconnectdb(conninfo.c_str());
  const bool ok = PQstatus(c) == CONNECTION_OK &&
                  Exec(c, "SET client_min_messages = warning; DROP SCHEMA IF EXISTS " + name +
                              " CASCADE; CREATE SCHEMA " + name);
  if (!ok) std::fprintf(stderr, "pg baseline: %s", PQerrorMessage(c));
  PQfinish(c);
  return ok ? WithPgOption(conninfo, "-csearch_path=" + name) : "";
}

}  // namespace a3p::bench
