#include "storage/pg_conn.h"

#include <poll.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace a3p::storage {

bool IsPostgres(std::string_view db) {
  if (db.starts_with("postgresql://") || db.starts_with("postgres://")) return true;
  // key=value pairs begin with a keyword: a path ("/data/a=b/a3p.db", "./x=y.db") never does.
  const std::size_t eq = db.find('=');
  if (eq == 0 || eq == std::string_view::npos) return false;
  for (const char c : db.substr(0, eq)) {
    if (!((c >= 'a' && c <= 'z') || c == '_' || c == ' ')) return false;
  }
  return true;
}

std::string DescribeDatabase(const std::string& db) {
  if (!IsPostgres(db)) return db;
  PQconninfoOption* opts = PQconninfoParse(db.c_str(), nullptr);
  if (opts == nullptr) return "a PostgreSQL database (its connection string does not parse)";
  std::string user, host, port, name;
  for (PQconninfoOption* o = opts; o->keyword != nullptr; ++o) {
    if (o->val == nullptr) continue;
    const std::string_view k = o->keyword;
    if (k == "user") user = o->val;
    if (k == "host") host = o->val;
    if (k == "port") port = o->val;
    if (k == "dbname") name = o->val;
  }
  PQconninfoFree(opts);
  return "postgresql://" + (user.empty() ? "" : user + "@") + host +
         (port.empty() ? "" : ":" + port) + "/" + name;
}

PgParams& PgParams::Add(std::int64_t v) { return Add(std::string_view(std::to_string(v))); }

PgParams& PgParams::Add(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return Add(std::string_view(buf));
}

PgParams& PgParams::Add(bool v) { return Add(std::string_view(v ? "t" : "f")); }

PgParams& PgParams::Add(std::string_view v) {
  if (v.find('\0') != std::string_view::npos) nul_ = true;
  values_.push_back(text_.size());
  text_.emplace_back(v);
  lengths_.push_back(static_cast<int>(v.size()));
  formats_.push_back(0);
  return *this;
}

PgParams& PgParams::Add(const std::optional<std::string>& v) {
  return v ? Add(std::string_view(*v)) : AddNull();
}

PgParams& PgParams::AddBytes(std::string_view v) {
  values_.push_back(text_.size());
  text_.emplace_back(v);
  lengths_.push_back(static_cast<int>(v.size()));
  formats_.push_back(1);
  return *this;
}

PgParams& PgParams::AddNull() {
  values_.push_back(std::nullopt);
  lengths_.push_back(0);
  formats_.push_back(0);
  return *this;
}

void PgParams::Clear() {
  text_.clear();
  values_.clear();
  lengths_.clear();
  formats_.clear();
  nul_ = false;
}

std::optional<std::string> PgResult::OptText(int row, int col) const {
  if (Null(row, col)) return std::nullopt;
  return std::string(Text(row, col));
}

std::int64_t PgResult::Int(int row, int col) const {
  return std::strtoll(PQgetvalue(r_.get(), row, col), nullptr, 10);
}

double PgResult::Double(int row, int col) const {
  return std::strtod(PQgetvalue(r_.get(), row, col), nullptr);
}

std::string PgResult::Bytes(int row, int col) const {
  if (Null(row, col)) return {};
  std::size_t n = 0;
  unsigned char* b =
      PQunescapeBytea(reinterpret_cast<const unsigned char*>(PQgetvalue(r_.get(), row, col)), &n);
  if (b == nullptr) return {};
  std::string out(reinterpret_cast<const char*>(b), n);
  PQfreemem(b);
  return out;
}

std::int64_t PgResult::affected() const { return std::strtoll(PQcmdTuples(r_.get()), nullptr, 10); }

StatusOr<std::unique_ptr<PgConn>> PgConn::Connect(const std::string& conninfo) {
  // Defaults first: what the connection string says (expanded from "dbname", last) wins.
  const char* keys[] = {"connect_timeout",
                        "keepalives",
                        "keepalives_idle",
                        "keepalives_interval",
                        "keepalives_count",
                        "tcp_user_timeout",
                        "target_session_attrs",
                        "application_name",
                        "dbname",
                        nullptr};
  const char* values[] = {
      "10", "1", "5", "2", "3", "10000", "read-write", "a3pd", conninfo.c_str(), nullptr};
  PGconn* c = PQconnectdbParams(keys, values, /*expand_dbname=*/1);
  if (c == nullptr) return UnavailableError("postgresql: out of memory connecting");
  if (PQstatus(c) != CONNECTION_OK) {
    std::string why = PQerrorMessage(c);
    while (!why.empty() && (why.back() == '\n' || why.back() == ' ')) why.pop_back();
    PQfinish(c);
    return UnavailableError("postgresql: cannot connect: " + why);
  }
  auto conn = std::unique_ptr<PgConn>(new PgConn(c));
  // Messages in a fixed form and no notices on stderr (the daemon's log is its own).
  PQsetNoticeProcessor(
      c, [](void*, const char*) {}, nullptr);
  RETURN_IF_ERROR(conn->Exec(conn->session_.c_str(), "session settings"));
  return conn;
}

PgConn::~PgConn() { PQfinish(c_); }

Status PgConn::Reconnect() {
  PQreset(c_);
  if (PQstatus(c_) != CONNECTION_OK) {
    std::string why = PQerrorMessage(c_);
    while (!why.empty() && (why.back() == '\n' || why.back() == ' ')) why.pop_back();
    return UnavailableError("postgresql: cannot reconnect: " + why);
  }
  broken_ = false;
  return Exec(session_.c_str(), "session settings");
}

StatusOr<std::vector<std::string>> PgConn::Notifications(std::chrono::milliseconds wait) {
  std::vector<std::string> out;
  const auto drain = [&] {
    while (PGnotify* n = PQnotifies(c_)) {
      out.emplace_back(n->extra);
      PQfreemem(n);
    }
  };
  const auto lost = [&](const char* how) {
    broken_ = true;
    return UnavailableError(std::string("postgresql: ") + how + ": " + PQerrorMessage(c_));
  };
  if (PQconsumeInput(c_) == 0) return lost("reading notifications");
  drain();
  if (!out.empty() || wait.count() <= 0) return out;
  pollfd p{PQsocket(c_), POLLIN, 0};
  if (p.fd < 0) return lost("no socket");
  const int ready = ::poll(&p, 1, static_cast<int>(wait.count()));
  if (ready < 0 && errno != EINTR) return lost("waiting for notifications");
  if (ready > 0) {
    if (PQconsumeInput(c_) == 0) return lost("reading notifications");
    drain();
  }
  return out;
}

Status PgConn::AddSessionSetting(const std::string& sql) {
  RETURN_IF_ERROR(Exec(sql.c_str(), "session settings"));
  session_ += " " + sql + ";";
  return OkStatus();
}

Status PgConn::Check(PGresult* r, std::string_view what, PgResult* out) {
  PgResult owned(r);
  const ExecStatusType st = r == nullptr ? PGRES_FATAL_ERROR : PQresultStatus(r);
  if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) {
    if (out != nullptr) *out = std::move(owned);
    return OkStatus();
  }
  const char* code = r == nullptr ? nullptr : PQresultErrorField(r, PG_DIAG_SQLSTATE);
  const std::string sqlstate = code == nullptr ? "" : code;
  std::string why = r == nullptr ? PQerrorMessage(c_) : PQresultErrorMessage(r);
  while (!why.empty() && (why.back() == '\n' || why.back() == ' ')) why.pop_back();
  const std::string m = "postgresql: " + std::string(what) + ": " + why +
                        (sqlstate.empty() ? "" : " (SQLSTATE " + sqlstate + ")");
  // Class 08: the connection; 57P0x: the server shutting down; 25006: a read-only transaction
  // (a standby after a failover); 40001/40P01: serialization failure, deadlock.
  if (PQstatus(c_) != CONNECTION_OK || sqlstate.starts_with("08") || sqlstate.starts_with("57P") ||
      sqlstate == "25006") {
    broken_ = true;  // the next transaction connects again (to the primary, wherever it is)
    return UnavailableError(m);
  }
  if (sqlstate == "40001" || sqlstate == "40P01") return UnavailableError(m);
  if (sqlstate == "23505") return AlreadyExistsError(m);
  return InternalError(m);
}

Status PgConn::Exec(const char* sql, std::string_view what) {
  return Check(PQexec(c_, sql), what, nullptr);
}

Status PgConn::Prepare(const char* name, const char* sql, std::string_view what) {
  return Check(PQprepare(c_, name, sql, 0, nullptr), what, nullptr);
}

StatusOr<PgResult> PgConn::Run(const char* name, const PgParams& p, std::string_view what) {
  if (p.nul_) return InvalidArgumentError(std::string(what) + ": text holds a NUL character");
  std::vector<const char*> values(p.values_.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    values[i] = p.values_[i] ? p.text_[*p.values_[i]].data() : nullptr;
  }
  PgResult out(nullptr);
  RETURN_IF_ERROR(Check(PQexecPrepared(c_, name, p.size(), values.data(), p.lengths_.data(),
                                       p.formats_.data(), /*resultFormat=*/0),
                        what, &out));
  return out;
}

bool PgConn::InTransaction() const {
  const PGTransactionStatusType t = PQtransactionStatus(c_);
  return t == PQTRANS_INTRANS || t == PQTRANS_INERROR || t == PQTRANS_ACTIVE;
}

}  // namespace a3p::storage
