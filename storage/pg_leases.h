// Task leases on PostgreSQL (storage/store.h, "Task leases"): the statements and their calls,
// on the store's connection. Rows are locked in task order by every statement that locks
// several, so a renewal and a checked write never wait for each other in a cycle.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "a3p/status.h"
#include "storage/pg_conn.h"
#include "storage/store.h"

namespace a3p::storage {

// (task, epoch) pairs a node holds.
using Held = std::span<const std::pair<std::int64_t, std::int64_t>>;

// Prepares the statements below on `db` (after each reconnect, as the store's own).
Status PrepareLeaseStatements(PgConn& db);

// As Store::TakeLease, RenewLeases, LostLeases and ReleaseLeases.
StatusOr<Lease> PgTakeLease(PgConn& db, std::int64_t task_id, const std::string& owner,
                            const std::string& url, std::int64_t ttl_ms);
StatusOr<std::vector<std::pair<std::int64_t, std::int64_t>>> PgRenewLeases(PgConn& db,
                                                                           const std::string& owner,
                                                                           Held held,
                                                                           std::int64_t ttl_ms);
StatusOr<std::vector<std::int64_t>> PgLostLeases(PgConn& db, const std::string& owner, Held held);
Status PgReleaseLeases(PgConn& db, const std::string& owner, Held held);
// As Store::MapLeases.
StatusOr<LeaseMap> PgMapLeases(PgConn& db);

}  // namespace a3p::storage
