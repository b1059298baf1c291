// The PostgreSQL baseline of http_bench: raw libpq inserts of the rows a3pd's batch phase logs,
// with nothing in between (no HTTP, no parsing, no learning).
#pragma once

#include <string>

namespace a3p::bench {

// Rows per second of `conns` connections, each inserting batches of 100 outcome rows (a table of
// the log's shape and indexes, with a unique report id per row) in one statement and one
// transaction each, for `seconds`; `synchronous_commit` is the sessions' setting ("on" or "off").
// Negative when the server cannot be reached (the reason on stderr).
double RawPgRowsPerSecond(const std::string& conninfo, int conns, double seconds,
                          const std::string& synchronous_commit);

}  // namespace a3p::bench
