// The storage phases of bench/http_bench, on the engine the bench was given: report ids through
// a retention window (a3pd's RSS), a CSV import against raw inserts of the same rows, start-up
// with a long log, and on PostgreSQL the batch rate against raw libpq inserts with
// synchronous_commit on and off. Each phase starts its own a3pd on a database of its own.
#pragma once

#include <filesystem>
#include <string>

namespace a3p::bench {

// A request body of 100 outcomes with report ids, unique per i.
std::string HundredOutcomes(long i);

struct StorageBench {
  std::filesystem::path bin;  // where a3pd is
  std::filesystem::path dir;  // the run's temporary folder
  std::string postgres;       // a connection string: the phases run there; empty: SQLite files
  double seconds = 5;         // per load phase

  // A database of its own for the phase `name`: a SQLite file in `dir`, or a new schema of
  // `postgres` (dropped first if a run left it).
  std::string Db(const std::string& name) const;
};

// Streams `ids` report ids in batches of 100 into a daemon whose --report-id-days window holds
// ~1 M ids at `batch_rate` outcomes/s, and into one that keeps every id; prints their RSS.
void ReportIdWindowPhase(const StorageBench& b, long ids, double batch_rate);
// Imports a CSV of `rows` rows with report ids; prints rows/s against raw inserts of the rows.
void ImportPhase(const StorageBench& b, long rows);
// Logs `outcomes` (an import), then times three start-ups.
void StartupPhase(const StorageBench& b, long outcomes);
// PostgreSQL only: batches of 100 against raw libpq inserts, synchronous_commit on and off.
void PostgresBatchPhase(const StorageBench& b);

}  // namespace a3p::bench
