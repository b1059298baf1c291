#include "bench/pg_baseline.h"

#include <libpq-fe.h>

#include <atomic>
#include <chrono>
#include <cstdio>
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

}  // namespace

double RawPgRowsPerSecond(const std::string& conninfo, int conns, double seconds,
                          const std::string& synchronous_commit) {
  {
    PGconn* c = PQconnectdb(conninfo.c_str());
    const bool ok = PQstatus(c) == CONNECTION_OK &&
                    Exec(c,
                         "DROP TABLE IF EXISTS bench_raw; CREATE TABLE bench_raw("
                         "id BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY, task_id BIGINT, "
                         "state TEXT, approach TEXT, duration DOUBLE PRECISION, next_state TEXT, "
                         "is_end BOOLEAN, report_id TEXT, received_ms BIGINT); "
                         "CREATE INDEX ON bench_raw(task_id, id); "
                         "CREATE UNIQUE INDEX ON bench_raw(task_id, report_id COLLATE \"C\") "
                         "WHERE report_id IS NOT NULL");
    if (!ok) std::fprintf(stderr, "pg baseline: %s", PQerrorMessage(c));
    PQfinish(c);
    if (!ok) return -1;
  }
  std::atomic<long> rows{0};
  std::atomic<bool> failed{false};
  const auto t0 = std::chrono::steady_clock::now();
  const auto until = t0 + std::chrono::duration<double>(seconds);
  std::vector<std::thread> ts;
  for (int t = 0; t < conns; ++t) {
    ts.emplace_back([&, t] {
      PGconn* c = PQconnectdb(conninfo.c_str());
      if (PQstatus(c) != CONNECTION_OK ||
          !Exec(c, "SET synchronous_commit = " + synchronous_commit)) {
        failed = true;
        PQfinish(c);
        return;
      }
      std::string sql;
      for (long batch = 0; std::chrono::steady_clock::now() < until; ++batch) {
        sql =
            "INSERT INTO bench_raw(task_id, state, approach, duration, next_state, is_end, "
            "report_id, received_ms) VALUES";
        for (int k = 0; k < 100; ++k) {
          char row[160];
          std::snprintf(row, sizeof row,
                        "%s(1,'NAV_PACKED','auto',%.2f,'TASK',false,'r%d-%ld-%d',1)", k ? "," : "",
                        60.0 + k * 0.01, t, batch, k);
          sql += row;
        }
        sql += " ON CONFLICT DO NOTHING RETURNING id, task_id, report_id";  // as a3pd's
        if (!Exec(c, sql)) {
          failed = true;
          break;
        }
        rows += 100;
      }
      PQfinish(c);
    });
  }
  for (std::thread& th : ts) th.join();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return failed ? -1 : static_cast<double>(rows.load()) / s;
}

}  // namespace a3p::bench
