// The PostgreSQL store's schema and statements (storage/postgres_store.cc): the migrations of
// storage/pg_migrations.h run under an advisory lock, and every statement the store runs,
// prepared by name after each connection (the lease statements: storage/pg_leases.h).
#pragma once

#include <cstddef>

#include "a3p/status.h"
#include "storage/pg_conn.h"

namespace a3p::storage {

inline constexpr std::size_t kRowsPerInsert = 32;  // as on SQLite: a statement's fixed cost shared
// The parameters of an outcome row, in this order: task_id, state, approach, duration, episode,
// next_state, is_end, report_id, at, received_ms, epoch.
inline constexpr int kOutcomeColumns = 11;

// Brings the database's schema to this a3pd's version, in one transaction; FailedPrecondition
// when the database is newer.
Status MigratePostgres(PgConn& db);
// Prepares the store's statements on `db` (after every connection).
Status PrepareStoreStatements(PgConn& db);

}  // namespace a3p::storage
