// PgConn: one libpq connection, the few calls a3p's PostgreSQL stores make, and every libpq
// result mapped to a Status in one place. Statements are prepared once by name and run with
// parameters only: no SQL text is ever built from data. Parameters and results travel as text
// (doubles with 17 significant digits, which round-trips), bytea as binary parameters.
//
// Status codes: a lost connection, a failover (the server is read-only now), a serialization
// failure or a deadlock are kUnavailable (the caller may retry the whole transaction); a unique
// violation is kAlreadyExists; anything else kInternal.
//
// Thread safety: none (one caller at a time, as for Store).
#pragma once

#include <libpq-fe.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "a3p/status.h"
#include "storage/store.h"  // IsPostgres

namespace a3p::storage {

// The parameters of one statement, as libpq takes them.
class PgParams {
 public:
  PgParams& Add(std::int64_t v);
  PgParams& Add(double v);
  PgParams& Add(bool v);
  PgParams& Add(std::string_view v);
  PgParams& Add(const std::optional<std::string>& v);  // NULL when absent
  PgParams& AddBytes(std::string_view v);              // bytea, binary
  PgParams& AddNull();
  void Clear();
  int size() const { return static_cast<int>(values_.size()); }

 private:
  friend class PgConn;
  std::vector<std::string> text_;                   // the values
  std::vector<std::optional<std::size_t>> values_;  // index into text_, or NULL
  std::vector<int> lengths_, formats_;
  bool nul_ = false;  // a text value held a NUL, which PostgreSQL text cannot
};

// A result; rows and columns from 0.
class PgResult {
 public:
  explicit PgResult(PGresult* r) : r_(r) {}
  int rows() const { return PQntuples(r_.get()); }
  bool Null(int row, int col) const { return PQgetisnull(r_.get(), row, col) != 0; }
  std::string_view Text(int row, int col) const {
    return {PQgetvalue(r_.get(), row, col),
            static_cast<std::size_t>(PQgetlength(r_.get(), row, col))};
  }
  std::optional<std::string> OptText(int row, int col) const;
  std::int64_t Int(int row, int col) const;
  double Double(int row, int col) const;
  bool Bool(int row, int col) const { return Text(row, col) == "t"; }
  std::string Bytes(int row, int col) const;  // a bytea column, decoded
  std::int64_t affected() const;              // rows an INSERT/UPDATE/DELETE touched
  std::string_view command() const { return PQcmdStatus(r_.get()); }  // "COMMIT", "ROLLBACK", ...

 private:
  struct Clear {
    void operator()(PGresult* r) const { PQclear(r); }
  };
  std::unique_ptr<PGresult, Clear> r_;
};

class PgConn {
 public:
  // Connects; what the connection string leaves unset gets a3pd's defaults: connect_timeout
  // 10 s, keepalives and tcp_user_timeout (a dead host is noticed in seconds, not hours), and
  // target_session_attrs=read-write (a standby is never written to). The session's settings
  // are fixed (client_encoding UTF8, extra_float_digits 3: doubles round-trip whatever the
  // server's default; DateStyle ISO, TimeZone UTC) and kept across reconnections.
  static StatusOr<std::unique_ptr<PgConn>> Connect(const std::string& conninfo);
  ~PgConn();
  PgConn(const PgConn&) = delete;
  PgConn& operator=(const PgConn&) = delete;

  // Runs SQL with no parameters (may hold several statements).
  Status Exec(const char* sql, std::string_view what);
  // Prepares `sql` under `name` (once per connection).
  Status Prepare(const char* name, const char* sql, std::string_view what);
  // Runs a prepared statement.
  StatusOr<PgResult> Run(const char* name, const PgParams& params, std::string_view what);
  // Inside a transaction block (or one that failed and waits for its ROLLBACK).
  bool InTransaction() const;
  // Whether the connection is fit for writing: up as far as libpq knows (a dead peer shows at
  // the next call), and no call since the last connection found the server read-only,
  // shutting down or the link broken.
  bool up() const { return PQstatus(c_) == CONNECTION_OK && !broken_; }
  void MarkBroken() { broken_ = true; }
  // A setting of every session from now on (run now, and again after each reconnection).
  Status AddSessionSetting(const std::string& sql);
  // Connects again with the same parameters (another host of a multi-host string, if that
  // is where the primary is now). Prepared statements are gone after it.
  Status Reconnect();
  // The payloads of the notifications (LISTEN) this session received, waiting up to `wait` for
  // one when none is in yet; empty when none came. Unavailable (and broken) when the link is.
  StatusOr<std::vector<std::string>> Notifications(std::chrono::milliseconds wait);

 private:
  explicit PgConn(PGconn* c) : c_(c) {}
  Status Check(PGresult* r, std::string_view what, PgResult* out);
  PGconn* c_;
  bool broken_ = false;
  std::string session_ =
      "SET client_min_messages = warning; SET client_encoding = 'UTF8'; "
      "SET extra_float_digits = 3; SET DateStyle = ISO; SET TimeZone = 'UTC';";
};

}  // namespace a3p::storage
