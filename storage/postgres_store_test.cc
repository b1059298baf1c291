// What only the PostgreSQL store has to show: its migrations, an unreachable server, and a
// connection lost at each point of a commit (the contract both engines keep: store_test.cc).
#include <gtest/gtest.h>
#include <libpq-fe.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "storage/pg_migrations.h"
#include "storage/store.h"
#include "storage/test_rows.h"
#include "tests/cut_proxy.h"
#include "tests/pg_server.h"

namespace a3p::storage {
namespace {

// The server this process's PostgreSQL tests use, or the test skipped (failed in CI).
#define A3P_PG_OR_SKIP(pg)                              \
  std::string why_##pg;                                 \
  test::PgServer* pg = test::SharedPgServer(&why_##pg); \
  if (pg == nullptr && std::getenv("CI") != nullptr) {  \
    FAIL() << why_##pg;                                 \
  }                                                     \
  if (pg == nullptr) {                                  \
    GTEST_SKIP() << why_##pg;                           \
  }                                                     \
  static_assert(true)

std::int64_t StoredRows(const std::string& db, std::int64_t task) {
  auto store = OpenStore(db);
  if (!store.ok()) return -1;
  const StatusOr<std::int64_t> n = (*store)->CountOutcomes(task);
  return n.ok() ? *n : -1;
}

// The connection dies at each point of a commit: before COMMIT is sent (the session ended while
// its transaction is open), on its way (dropped: the server never gets it), after the server
// got it (its answer lost), with the old session ended by the server or still there (Commit
// then ends it before it asks). Each time Commit says what happened: Ok exactly when the rows
// are stored, once; and the store goes on on a new connection.
TEST(PostgresCommitTest, AConnectionLostAtAnyPointOfACommitIsToldExactly) {
  A3P_PG_OR_SKIP(pg);
  const char* const kPoints[] = {"before COMMIT", "COMMIT dropped", "answer lost",
                                 "answer lost, the old session still on the server"};
  for (int point = 0; point < 4; ++point) {
    SCOPED_TRACE(kPoints[point]);
    const std::string direct = pg->NewSchema();
    // The prepared COMMIT's Bind message: an unnamed portal, then the statement's name.
    test::CutProxy proxy(pg->port(), std::string("\0commit\0", 8),
                         point == 1   ? test::CutProxy::Cut::kBeforeMarker
                         : point == 2 ? test::CutProxy::Cut::kAfterMarker
                                      : test::CutProxy::Cut::kAfterMarkerServerKept);
    std::string via = direct;  // before COMMIT: no proxy (the session is ended from outside)
    const std::string port = "port=" + std::to_string(pg->port());
    if (point > 0) via.replace(via.find(port), port.size(), "port=" + std::to_string(proxy.port()));
    auto opened = OpenStore(via);
    ASSERT_TRUE(opened.ok()) << opened.status().ToString();
    Store& store = **opened;
    const TaskRecord t = *store.EnsureTask("r1", "t", "robust", 5);
    ASSERT_TRUE(store.Begin().ok());
    std::vector<LogRow> rows{Row(t.id, 1.0, "a"), Row(t.id, 2.0, "b"), Row(t.id, 3.0)};
    for (LogRow& r : rows) ASSERT_TRUE(store.InsertOutcome(&r).ok());
    if (point == 0) {
      PGconn* c = PQconnectdb(pg->conninfo().c_str());
      PQclear(PQexec(c,
                     "SELECT pg_terminate_backend(pid) FROM pg_stat_activity "
                     "WHERE state = 'idle in transaction' AND application_name = 'a3pd'"));
      PQfinish(c);
    }
    const Status committed = store.Commit();
    if (!committed.ok()) store.Rollback();
    if (point > 0) {
      EXPECT_TRUE(proxy.cut());
    }
    const std::int64_t stored = StoredRows(direct, t.id);
    if (point < 2) {
      EXPECT_EQ(committed.code(), StatusCode::kUnavailable) << committed.ToString();
      EXPECT_EQ(stored, 0);
    } else {
      EXPECT_TRUE(committed.ok()) << committed.ToString();
      EXPECT_EQ(stored, 3);
    }
    // And on: the next transaction reconnects.
    ASSERT_TRUE(store.Begin().ok());
    LogRow more = Row(t.id, 4.0, "c");
    ASSERT_TRUE(store.InsertOutcome(&more).ok());
    ASSERT_TRUE(store.Commit().ok());
    EXPECT_EQ(StoredRows(direct, t.id), stored + 1);
  }
}

// A log an a3pd of schema version 2 wrote (64-bit hashes) migrates keeping every outcome; a row
// that repeats a report id in its task (a hash collision, two daemons once on one database)
// keeps its outcome and loses the id, so that the log's unique index can be built.
TEST(PostgresStoreTest, MigratesVersion2LogsLosingNoOutcome) {
  A3P_PG_OR_SKIP(pg);
  const std::string db = pg->NewSchema();
  PGconn* c = PQconnectdb(db.c_str());
  ASSERT_EQ(PQstatus(c), CONNECTION_OK);
  std::string sql = "BEGIN; CREATE TABLE a3p_schema(version INTEGER NOT NULL);";
  for (std::size_t v = 0; v < 2; ++v) sql += std::string(PgMigrations()[v]);
  sql +=
      "INSERT INTO a3p_schema VALUES(2); INSERT INTO robots(name) VALUES('r1');"
      "INSERT INTO tasks(robot_id, name, profile, created_ms) VALUES(1, 't', 'robust', 5);"
      "INSERT INTO tasks(robot_id, name, profile, created_ms) VALUES(1, 'u', 'robust', 5);"
      "INSERT INTO snapshots VALUES(1, 3, '\\x00');"
      "INSERT INTO report_hashes(task_id, hashes) VALUES(1, '\\x0102030405060708');";
  for (int i = 1; i <= 300; ++i) {
    // Task 1: ids id-1..id-299 but every 50th repeats the previous row's; task 2: id-7 too.
    const int task = i == 300 ? 2 : 1;
    const std::string rid = i % 50 == 0 ? "id-" + std::to_string(i - 1)
                            : i == 300  ? "id-7"
                                        : "id-" + std::to_string(i);
    sql +=
        "INSERT INTO outcomes(task_id, state, approach, duration, is_end, report_id, "
        "report_hash, received_ms) VALUES(" +
        std::to_string(task) + ", 'NAV', 'auto', " + std::to_string(i) + ", false, '" + rid +
        "', 42, 7);";
  }
  sql += "COMMIT;";
  PGresult* r = PQexec(c, sql.c_str());
  ASSERT_EQ(PQresultStatus(r), PGRES_COMMAND_OK) << PQerrorMessage(c);
  PQclear(r);
  PQfinish(c);

  auto store = OpenStore(db);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  int rows = 0, keyed = 0;
  ASSERT_TRUE((*store)
                  ->ScanOutcomes(1, 0,
                                 [&](const LogRow& row) {
                                   ++rows;
                                   EXPECT_EQ(row.duration, rows);
                                   keyed += row.report_id ? 1 : 0;
                                   EXPECT_EQ(row.report_id.has_value(), rows % 50 != 0) << rows;
                                   return true;
                                 })
                  .ok());
  EXPECT_EQ(rows, 299);
  EXPECT_EQ(keyed, 294);
  EXPECT_EQ(*(*store)->CountOutcomes(2), 1);
  EXPECT_FALSE((*store)->GetSnapshot(1)->has_value());
  // The index holds from now on: a repeat is left out.
  ASSERT_TRUE((*store)->Begin().ok());
  LogRow again = Row(1, 1.0, "id-1");
  ASSERT_TRUE((*store)->InsertOutcome(&again).ok());
  ASSERT_TRUE((*store)->Commit().ok());
  EXPECT_EQ(again.id, 0);
}

TEST(PostgresStoreTest, MigratesOnceAndRefusesANewerSchema) {
  A3P_PG_OR_SKIP(pg);
  const std::string db = pg->NewSchema();
  ASSERT_TRUE(OpenStore(db).ok());
  ASSERT_TRUE(OpenStore(db).ok());  // reopening migrates nothing
  PGconn* c = PQconnectdb(db.c_str());
  PGresult* r = PQexec(c, "SELECT version FROM a3p_schema");
  ASSERT_EQ(PQntuples(r), 1);
  EXPECT_EQ(PQgetvalue(r, 0, 0), std::to_string(PgMigrations().size()));
  PQclear(r);
  PQclear(PQexec(c, "UPDATE a3p_schema SET version = 99"));
  PQfinish(c);
  const auto s = OpenStore(db);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.status().message().find("newer"), std::string::npos);
}

TEST(PostgresStoreTest, AnUnreachableServerIsUnavailableAndNamedWithoutItsPassword) {
  const std::string db = "postgresql://a3p:s3cret@127.0.0.1:1/a3p?connect_timeout=2";
  const auto s = OpenStore(db);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kUnavailable);
  EXPECT_EQ(DescribeDatabase(db), "postgresql://a3p@127.0.0.1:1/a3p");
  EXPECT_EQ(s.status().message().find("s3cret"), std::string::npos);
}

}  // namespace
}  // namespace a3p::storage
