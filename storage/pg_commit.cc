#include "storage/pg_commit.h"

#include <sys/random.h>

#include <algorithm>
#include <chrono>
#include <thread>

namespace a3p::storage {
namespace {

// How long Commit tries to learn a lost commit's outcome: a Patroni failover takes 2-10 s.
constexpr auto kResolveFor = std::chrono::seconds(30);
constexpr auto kMaxPause = std::chrono::milliseconds(1000);
// Tokens older than this are dropped (a commit is resolved within kResolveFor of it).
constexpr std::int64_t kTokenKeepMs = 3600 * 1000;
constexpr int kPruneEvery = 1024;  // commits

// 128 random bits from the kernel: unique across every a3pd and every restart.
StatusOr<std::string> NewToken() {
  std::string token(16, '\0');
  if (::getrandom(token.data(), token.size(), 0) != static_cast<ssize_t>(token.size())) {
    return InternalError("getrandom failed: no token for the commit");
  }
  return token;
}

std::int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

Status PgCommits::Prepare(PgConn& db) {
  const std::pair<const char*, const char*> all[] = {
      {"commit", "COMMIT"},
      {"commit_token", "INSERT INTO a3p_commits(token, at_ms) VALUES($1, $2)"},
      {"prune_tokens", "DELETE FROM a3p_commits WHERE at_ms < $1"},
      {"find_token", "SELECT 1 FROM a3p_commits WHERE token = $1"},
      // backend_start as text in this session's fixed DateStyle and TimeZone (pg_conn.h), and
      // read back as the timestamp it spells.
      {"session",
       "SELECT pid, backend_start::text FROM pg_stat_activity WHERE pid = pg_backend_pid()"},
      {"end_session",
       "SELECT pg_terminate_backend(pid) FROM pg_stat_activity "
       "WHERE pid = $1 AND backend_start = $2::timestamptz"},
      {"session_alive",
       "SELECT count(*) FROM pg_stat_activity WHERE pid = $1 AND backend_start = $2::timestamptz"},
      {"in_recovery", "SELECT pg_is_in_recovery()"},
  };
  for (const auto& [name, sql] : all) RETURN_IF_ERROR(db.Prepare(name, sql, name));
  ASSIGN_OR_RETURN(PgResult q, db.Run("session", PgParams(), "session"));
  if (q.rows() != 1) return InternalError("postgresql: this session is not in pg_stat_activity");
  session_ = {q.Int(0, 0), std::string(q.Text(0, 1))};
  return OkStatus();
}

Status PgCommits::Commit(PgConn& db, const std::function<Status()>& reconnect) {
  ASSIGN_OR_RETURN(const std::string token, NewToken());
  const std::int64_t now = NowMs();
  PgParams p;
  p.AddBytes(token).Add(now);
  RETURN_IF_ERROR(db.Run("commit_token", p, "commit").status());  // COMMIT not sent yet
  if (++commits_ % kPruneEvery == 0) {
    PgParams old;
    old.Add(now - kTokenKeepMs);
    RETURN_IF_ERROR(db.Run("prune_tokens", old, "commit").status());
  }
  const Session asked = session_;
  StatusOr<PgResult> r = db.Run("commit", PgParams(), "commit");
  if (r.ok()) {
    // A COMMIT of a transaction that failed earlier answers "ROLLBACK", and no error.
    if (r->command() == "COMMIT") return OkStatus();
    return InternalError("postgresql: commit: the transaction had failed and was rolled back");
  }
  if (db.up() && r.status().code() != StatusCode::kUnavailable) return r.status();
  in_doubt_.fetch_add(1, std::memory_order_relaxed);
  return Resolve(db, reconnect, token, asked, r.status());
}

Status PgCommits::Resolve(PgConn& db, const std::function<Status()>& reconnect,
                          const std::string& token, const Session& asked, const Status& failure) {
  const auto give_up = std::chrono::steady_clock::now() + kResolveFor;
  Status last = failure;
  for (auto pause = std::chrono::milliseconds(50);; pause = std::min(pause * 2, kMaxPause)) {
    if (Status s = reconnect(); s.ok()) {
      StatusOr<bool> found = FindToken(db, token, asked);
      if (found.ok() && *found) {
        const Status confirmed = Confirm(db);
        if (confirmed.ok()) return OkStatus();
        found = confirmed;  // ask again
      }
      if (found.ok()) {
        return UnavailableError(
            "postgresql: the connection failed during COMMIT, which did not happen: nothing of "
            "it is stored (" +
            failure.message() + ")");
      }
      last = found.status();
    } else {
      last = s;
    }
    if (std::chrono::steady_clock::now() + pause > give_up) break;
    std::this_thread::sleep_for(pause);  // the server is away: ask again in a while
  }
  return DataLossError("postgresql: the connection failed during COMMIT and for " +
                       std::to_string(kResolveFor.count()) +
                       " s no server could say whether it happened: whether its rows are in "
                       "the log is unknown (" +
                       last.message() + ")");
}

StatusOr<bool> PgCommits::FindToken(PgConn& db, const std::string& token, const Session& asked) {
  // A standby may lag behind the primary: only the primary can say the token is not there.
  ASSIGN_OR_RETURN(PgResult r, db.Run("in_recovery", PgParams(), "ask for the primary"));
  if (r.Bool(0, 0)) return UnavailableError("postgresql: connected to a standby");
  PgParams s;
  s.Add(asked.pid).Add(std::string_view(asked.started));
  RETURN_IF_ERROR(db.Run("end_session", s, "end the old session").status());
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  for (;;) {
    ASSIGN_OR_RETURN(PgResult q, db.Run("session_alive", s, "wait for the old session"));
    if (q.Int(0, 0) == 0) break;
    if (std::chrono::steady_clock::now() > give_up) {
      return UnavailableError("postgresql: the old session does not end");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));  // until it has ended
  }
  PgParams t;
  t.AddBytes(token);
  ASSIGN_OR_RETURN(PgResult q, db.Run("find_token", t, "find the commit's token"));
  return q.rows() == 1;
}

Status PgCommits::Confirm(PgConn& db) {
  ASSIGN_OR_RETURN(const std::string token, NewToken());
  RETURN_IF_ERROR(db.Exec("BEGIN", "confirm"));
  RETURN_IF_ERROR(db.Exec("SET LOCAL synchronous_commit = on", "confirm"));
  PgParams p;
  p.AddBytes(token).Add(NowMs());
  RETURN_IF_ERROR(db.Run("commit_token", p, "confirm").status());
  ASSIGN_OR_RETURN(PgResult r, db.Run("commit", PgParams(), "confirm"));
  if (r.command() != "COMMIT") return UnavailableError("postgresql: confirm: rolled back");
  return OkStatus();
}

}  // namespace a3p::storage
