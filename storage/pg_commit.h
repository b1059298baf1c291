// PgCommits: COMMIT on PostgreSQL that always says whether it happened.
//
// A connection can die while COMMIT is on its way or its answer is (the server failed over, the
// network broke): the commit may have happened or not, and neither "not written" (a retry would
// store the rows twice) nor "written" (they might be lost) is safe to assume. So every commit
// writes a random 128-bit token in its own transaction (table a3p_commits), and when COMMIT fails
// on the connection, Commit reconnects (to the primary wherever it is now), makes sure the old
// session is gone (terminated if it still runs on the same server: a COMMIT waiting for its
// synchronous standby is not visible until then), and asks whether the token is there: Ok if it
// is, Unavailable ("nothing of it is stored") if not. Found, it may still be on the primary
// alone (an ended session's COMMIT that was waiting for its synchronous standby is committed
// locally, not yet replicated): Ok waits until one more commit, on the new session with
// synchronous_commit on, has been confirmed, which covers every earlier one. When no server can
// be asked for kResolveFor, DataLoss: whether the transaction was committed is unknown.
//
// Thread safety: none (the store's caller serialises).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "a3p/status.h"
#include "storage/pg_conn.h"

namespace a3p::storage {

class PgCommits {
 public:
  // Prepares its statements on `db` and notes the session: after every (re)connection.
  Status Prepare(PgConn& db);
  // Commits the open transaction of `db`; `reconnect` connects again and calls Prepare.
  Status Commit(PgConn& db, const std::function<Status()>& reconnect);
  // Commits whose answer was lost and that were asked for by their token. Any thread.
  std::int64_t in_doubt() const { return in_doubt_.load(std::memory_order_relaxed); }

 private:
  // A session: its backend's pid and start, as pg_stat_activity has them.
  struct Session {
    std::int64_t pid = 0;
    std::string started;
  };
  Status Resolve(PgConn& db, const std::function<Status()>& reconnect, const std::string& token,
                 const Session& asked, const Status& failure);
  // On a fresh session: ends `asked` if this server still runs it, then looks for the token.
  StatusOr<bool> FindToken(PgConn& db, const std::string& token, const Session& asked);
  // Commits one more token with synchronous_commit on: when it is confirmed, so is all before.
  Status Confirm(PgConn& db);

  Session session_;
  std::int64_t commits_ = 0;
  std::atomic<std::int64_t> in_doubt_{0};  // read by in_doubt() from any thread
};

}  // namespace a3p::storage
