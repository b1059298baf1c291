// Task leases on PostgreSQL: storage/pg_leases.h.
#include "storage/pg_leases.h"

#include <algorithm>
#include <map>

namespace a3p::storage {
namespace {

// An array literal of the tasks (or their epochs) of `held`: integers only, no text of anyone's.
std::string IntArray(Held held, bool epochs) {
  std::string out = "{";
  for (const auto& [task, epoch] : held) {
    if (out.size() > 1) out += ',';
    out += std::to_string(epochs ? epoch : task);
  }
  return out + "}";
}

}  // namespace

// The schema's announcement channel (Store::Announce), as an SQL expression.
#define A3P_CHANNEL                                                   \
  "'a3p.' || CASE WHEN octet_length(s) <= 48 THEN s ELSE md5(s) END " \
  "FROM (SELECT replace(current_schema(), '\"', '') AS s) AS schema_name"

Status PrepareLeaseStatements(PgConn& db) {
  const std::pair<const char*, const char*> all[] = {
      // A take: a first lease, or one that expired or is the taker's own, with a new epoch.
      {"take_lease",
       "INSERT INTO task_leases(task_id, owner, url, epoch, expires_at) "
       "SELECT $1::bigint, $2::text, $3::text, 1, "
       "clock_timestamp() + $4::bigint * interval '1 millisecond' "
       "WHERE EXISTS (SELECT 1 FROM tasks WHERE id = $1::bigint) "
       "ON CONFLICT(task_id) DO UPDATE SET owner = excluded.owner, url = excluded.url, "
       "epoch = task_leases.epoch + 1, expires_at = excluded.expires_at "
       "WHERE task_leases.expires_at <= clock_timestamp() OR task_leases.owner = excluded.owner "
       "RETURNING owner, url, epoch, "
       "(extract(epoch FROM expires_at - clock_timestamp()) * 1000)::bigint"},
      {"get_lease",
       "SELECT owner, url, epoch, "
       "(extract(epoch FROM expires_at - clock_timestamp()) * 1000)::bigint "
       "FROM task_leases WHERE task_id = $1"},
      // Renewals, checks and releases lock the lease rows in task order: a renewal (the
      // node's own thread) and a checked write never wait for each other in a cycle.
      {"renew_leases",
       "UPDATE task_leases l SET expires_at = "
       "clock_timestamp() + $4::bigint * interval '1 millisecond' "
       "FROM (SELECT task_id FROM task_leases "
       "WHERE (task_id, epoch) IN (SELECT * FROM unnest($1::bigint[], $2::bigint[])) "
       "AND owner = $3 AND expires_at > clock_timestamp() ORDER BY task_id FOR UPDATE) s "
       "WHERE l.task_id = s.task_id RETURNING l.task_id, l.epoch"},
      // By epoch too: an earlier incarnation's check locks nothing of its successor's.
      {"check_leases",
       "SELECT task_id, epoch FROM task_leases "
       "WHERE (task_id, epoch) IN (SELECT * FROM unnest($1::bigint[], $2::bigint[])) AND "
       "owner = $3 AND expires_at > clock_timestamp() ORDER BY task_id FOR SHARE"},
      {"release_leases",
       "UPDATE task_leases l SET expires_at = clock_timestamp() "
       "FROM (SELECT task_id FROM task_leases "
       "WHERE (task_id, epoch) IN (SELECT * FROM unnest($1::bigint[], $2::bigint[])) "
       "AND owner = $3 ORDER BY task_id FOR UPDATE) s "
       "WHERE l.task_id = s.task_id"},
      // One URL per node: the one of its latest lease (a node restarted on another port).
      {"lease_holders",
       "SELECT DISTINCT ON (owner) owner, url FROM task_leases "
       "WHERE expires_at > clock_timestamp() ORDER BY owner, expires_at DESC"},
      // A schema's channel: its name, quoted as an identifier by the caller (no quote in it).
      // (A long schema name by its hash: a channel name has at most 63 bytes.)
      {"announcement_channel", "SELECT " A3P_CHANNEL},
      {"announce", "SELECT pg_notify((SELECT " A3P_CHANNEL "), p) FROM unnest($1::text[]) AS p"},
      {"unheld_tasks",
       "SELECT r.name, t.name FROM tasks t JOIN robots r ON r.id = t.robot_id "
       "WHERE NOT EXISTS (SELECT 1 FROM task_leases l WHERE l.task_id = t.id "
       "AND l.expires_at > clock_timestamp()) ORDER BY r.name, t.name"},
  };
  for (const auto& [name, sql] : all) RETURN_IF_ERROR(db.Prepare(name, sql, name));
  return OkStatus();
}
#undef A3P_CHANNEL

StatusOr<Lease> PgTakeLease(PgConn& db, std::int64_t task_id, const std::string& owner,
                            const std::string& url, std::int64_t ttl_ms) {
  PgParams p;
  p.Add(task_id).Add(std::string_view(owner)).Add(std::string_view(url)).Add(ttl_ms);
  ASSIGN_OR_RETURN(PgResult q, db.Run("take_lease", p, "take a lease"));
  if (q.rows() == 0) {  // another node's, unexpired
    PgParams g;
    g.Add(task_id);
    ASSIGN_OR_RETURN(q, db.Run("get_lease", g, "read a lease"));
    if (q.rows() == 0) return NotFoundError("no task " + std::to_string(task_id));
  }
  return Lease{std::string(q.Text(0, 0)), std::string(q.Text(0, 1)), q.Int(0, 2), q.Int(0, 3)};
}

StatusOr<std::vector<std::pair<std::int64_t, std::int64_t>>> PgRenewLeases(PgConn& db,
                                                                           const std::string& owner,
                                                                           Held held,
                                                                           std::int64_t ttl_ms) {
  if (held.empty()) return std::vector<std::pair<std::int64_t, std::int64_t>>{};
  PgParams p;
  p.Add(std::string_view(IntArray(held, /*epochs=*/false)))
      .Add(std::string_view(IntArray(held, /*epochs=*/true)))
      .Add(std::string_view(owner))
      .Add(ttl_ms);
  ASSIGN_OR_RETURN(PgResult q, db.Run("renew_leases", p, "renew leases"));
  std::vector<std::pair<std::int64_t, std::int64_t>> out;
  for (int i = 0; i < q.rows(); ++i) out.emplace_back(q.Int(i, 0), q.Int(i, 1));
  std::sort(out.begin(), out.end());
  return out;
}

StatusOr<std::vector<std::int64_t>> PgLostLeases(PgConn& db, const std::string& owner, Held held) {
  PgParams p;
  p.Add(std::string_view(IntArray(held, /*epochs=*/false)))
      .Add(std::string_view(IntArray(held, /*epochs=*/true)))
      .Add(std::string_view(owner));
  ASSIGN_OR_RETURN(PgResult q, db.Run("check_leases", p, "check leases"));
  std::map<std::int64_t, std::int64_t> current;
  for (int i = 0; i < q.rows(); ++i) current[q.Int(i, 0)] = q.Int(i, 1);
  std::vector<std::int64_t> lost;
  for (const auto& [task, epoch] : held) {
    const auto it = current.find(task);
    if (it == current.end() || it->second != epoch) lost.push_back(task);
  }
  return lost;
}

Status PgReleaseLeases(PgConn& db, const std::string& owner, Held held) {
  if (held.empty()) return OkStatus();
  PgParams p;
  p.Add(std::string_view(IntArray(held, /*epochs=*/false)))
      .Add(std::string_view(IntArray(held, /*epochs=*/true)))
      .Add(std::string_view(owner));
  return db.Run("release_leases", p, "release leases").status();
}

StatusOr<LeaseMap> PgMapLeases(PgConn& db) {
  LeaseMap map;
  const PgParams none;
  ASSIGN_OR_RETURN(const PgResult holders, db.Run("lease_holders", none, "list lease holders"));
  for (int i = 0; i < holders.rows(); ++i) {
    map.holders.emplace_back(holders.Text(i, 0), holders.Text(i, 1));
  }
  ASSIGN_OR_RETURN(const PgResult unheld, db.Run("unheld_tasks", none, "list tasks nobody holds"));
  for (int i = 0; i < unheld.rows(); ++i)
    map.unheld.emplace_back(unheld.Text(i, 0), unheld.Text(i, 1));
  return map;
}

}  // namespace a3p::storage
