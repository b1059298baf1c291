// The PostgreSQL baseline of http_bench: raw libpq inserts of the rows a3pd's batch phase logs,
// with nothing in between (no HTTP, no parsing, no learning).
#pragma once

#include <string>

namespace a3p::bench {

// Rows per second of `conns` connections, each inserting batches of 100 outcome rows (a table of
// the log's shape and indexes, with a unique report id per row) in one prepared statement and
// one transaction each, for `seconds`; `synchronous_commit` is the sessions' setting ("on" or
// "off"). Negative when the server cannot be reached (the reason on stderr).
double RawPgRowsPerSecond(const std::string& conninfo, int conns, double seconds,
                          const std::string& synchronous_commit);

// Rows per second of one connection inserting the rows of an http_bench CSV (robot, task, state,
// approach, duration, report_id) into such a table, 100 per prepared statement, all in one
// transaction: what a3pd's import does with them, and nothing else. Negative on failure.
double RawPgImportRowsPerSecond(const std::string& conninfo, const std::string& csv);

// `conninfo` with a server option (a -c setting) added, in the string's own syntax (a URI's
// query or a key=value pair).
std::string WithPgOption(const std::string& conninfo, const std::string& option);

// A new, empty schema `name` (dropped first if it exists) and `conninfo` set to use it; empty
// when the server cannot be reached (the reason on stderr). `name` is ours, never user text.
std::string PgSchema(const std::string& conninfo, const std::string& name);

}  // namespace a3p::bench
