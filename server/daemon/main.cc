// a3pd: the a3p daemon. `a3pd --help` lists the options with their defaults (server/daemon/config.h
// defines them); docs/ops.md explains them.
#include <malloc.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "a3p/command_line.h"
#include "server/daemon/config.h"
#include "server/daemon/options.h"
#include "server/http/http_server.h"
#include "server/service/auth.h"
#include "server/service/change_relay.h"
#include "server/service/service.h"
#include "storage/backup.h"
#include "storage/database_file.h"
#include "storage/fenced_store.h"
#include "storage/sqlite_page_cache.h"
#include "storage/store.h"
#include "storage/token_store.h"

namespace {

using a3p::server::DaemonSettings;

// A database file this start made: a start that fails leaves no new file behind (a typo in a
// flag must not leave an empty database where the operator expects none).
std::string g_made_db;

[[noreturn]] void Die(const std::string& why) {
  std::fprintf(stderr, "a3pd: %s\n", why.c_str());
  if (!g_made_db.empty()) {
    for (const char* suffix : {"", "-wal", "-shm", "-lock"}) {
      std::remove((g_made_db + suffix).c_str());
    }
  }
  std::exit(a3p::kUsageExit);
}

// Adopts the first line of `file` as a token of `role`. A secret stored already keeps what it
// has: say so when that is not what the file asks for (another role, or revoked).
void AdoptFile(a3p::server::Auth& auth, const std::string& role, const std::string& file) {
  std::ifstream in(file);
  std::string secret;
  std::getline(in, secret);
  while (!secret.empty() && (secret.back() == '\r' || secret.back() == ' ')) secret.pop_back();
  std::optional<a3p::server::TokenInfo> stored;
  if (a3p::Status st = auth.Adopt(secret, role, "from " + file, &stored); !st.ok())
    Die(file + ": " + st.message());
  if (stored && stored->role != role) {
    std::fprintf(stderr,
                 "a3pd: warning: the token in %s is stored already as %s (token %s), not %s: it "
                 "keeps that role. To have a %s token, give this file a new secret\n",
                 file.c_str(), stored->role.c_str(), stored->id.c_str(), role.c_str(),
                 role.c_str());
  }
  if (stored && stored->revoked_ms) {
    std::fprintf(stderr,
                 "a3pd: warning: the token in %s was revoked (token %s): requests with it are "
                 "refused; give this file a new secret\n",
                 file.c_str(), stored->id.c_str());
  }
}

// The token registry, with the adopted admin token when one is given.
std::unique_ptr<a3p::server::Auth> Tokens(const DaemonSettings& s) {
  std::unique_ptr<a3p::storage::TokenStore> store;
  auto opened = a3p::storage::TokenStore::Open(s.db);
  if (!opened.ok())
    Die("cannot open the tokens of " + a3p::storage::DescribeDatabase(s.db) + ": " +
        opened.status().ToString());
  if (!s.insecure_no_auth) {
    store = std::move(opened).value();
  } else if (auto all = (*opened)->All(); all.ok()) {
    std::size_t live = 0;
    for (const auto& t : *all) live += t.revoked_ms ? 0 : 1;
    if (live > 0) {
      std::fprintf(stderr,
                   "a3pd: warning: --insecure-no-auth: the %zu tokens this database holds are not "
                   "asked for; anyone who reaches %s may read and write every task\n",
                   live, s.listen.c_str());
    }
  }
  auto auth = a3p::server::Auth::Open(std::move(store));
  if (!auth.ok())
    Die("cannot load the tokens of " + a3p::storage::DescribeDatabase(s.db) + ": " +
        auth.status().ToString());
  if (s.admin_token_file) AdoptFile(**auth, "admin", *s.admin_token_file);
  for (const std::string& spec : s.token_files) {
    std::string role, file;
    (void)a3p::server::SplitTokenFile(spec, &role, &file);  // checked by CheckSettings
    AdoptFile(**auth, role, file);
  }
  return std::move(auth).value();
}

// Writes the URL a client on this host reaches the daemon at (0.0.0.0 and :: as loopback), by
// rename so a probe never reads half of it.
void WriteAddress(const std::string& file, const std::string& host, int port, bool tls) {
  std::string h = host == "0.0.0.0" ? "127.0.0.1" : host == "::" ? "::1" : host;
  if (h.find(':') != std::string::npos) h = "[" + h + "]";
  const std::string tmp = file + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << (tls ? "https://" : "http://") << h << ":" << port << "\n";
    if (!out) Die("cannot write --address-file " + file);
  }
  if (std::rename(tmp.c_str(), file.c_str()) != 0) Die("cannot write --address-file " + file);
}

// --restore: the backup checked and copied to --db, which must not exist.
int Restore(const DaemonSettings& s) {
  if (auto problem = a3p::storage::DatabaseProblem(s.db)) Die(*problem);
  auto info = a3p::storage::RestoreDatabase(*s.restore, s.db);
  if (!info.ok()) Die("cannot restore " + *s.restore + ": " + info.status().message());
  std::printf("restored %s to %s: %lld steps of %lld tasks (up to log id %lld)\n",
              s.restore->c_str(), s.db.c_str(), static_cast<long long>(info->steps),
              static_cast<long long>(info->tasks), static_cast<long long>(info->last_log_id));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Blocks of 1 MiB and more come from mmap and go back to the system when freed (the report-id
  // sets' tables of 2 MiB and more are mapped on their own: storage/huge_pages.h). glibc's default
  // raises this bound as large blocks are freed, until such tables come from the heap, which
  // fragments: with ids streaming through a retention window, RSS grew ~17 MB per million ids where
  // it now stays flat (docs/ops.md "Report ids").
  mallopt(M_MMAP_THRESHOLD, 1 << 20);
  DaemonSettings settings = a3p::server::ParseSettings(argc, argv);
  if (settings.restore) return Restore(settings);

  // SIGINT and SIGTERM are taken by one thread with sigwait, so no handler runs in a worker.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  // A SQLite file is this process's alone (the lock); a PostgreSQL server keeps its own.
  const bool postgres = a3p::storage::IsPostgres(settings.db);
  std::optional<a3p::storage::DatabaseLock> lock;
  if (!postgres) {
    // Before the first connection: the caches of all of them (the store's StoreOptions::cache_mb,
    // and room for the tokens', the checkpointer's and temporary pages), resident from the start
    // (docs/ops.md, "Storage engines"). Refused, SQLite's own allocation serves as well.
    if (const a3p::Status s =
            a3p::storage::UseHugePagesForSqliteCache(settings.store.cache_mb + 16);
        !s.ok()) {
      std::fprintf(stderr, "a3pd: SQLite's page cache stays in ordinary pages: %s\n",
                   s.message().c_str());
    }
    if (auto problem = a3p::storage::DatabaseProblem(settings.db)) Die(*problem);
    if (!std::filesystem::exists(settings.db)) g_made_db = settings.db;
    auto taken = a3p::storage::DatabaseLock::Take(settings.db);
    if (!taken.ok()) Die(taken.status().message());
    lock.emplace(std::move(taken).value());
    a3p::storage::RemoveStaleCopies(settings.db);
  }
  a3p::storage::StoreOptions store_options = settings.store;
  if (!settings.node.empty()) {
    // A node paused mid-transaction holds its lease rows at most a lease; and the writer waits
    // for a row lock no longer either (its leases would lapse meanwhile).
    store_options.idle_in_transaction_ms = settings.lease_ms;
    store_options.lock_timeout_ms = settings.lease_ms;
  }
  auto store = a3p::storage::OpenStore(settings.db, store_options);
  if (!store.ok()) Die(a3p::storage::ExplainOpenFailure(settings.db, store.status()));
  // A node of a cluster: its leases on a connection of their own, its writes fenced by them.
  std::unique_ptr<a3p::storage::Store> writer = std::move(store).value();
  std::shared_ptr<a3p::server::Ownership> own;
  if (!settings.node.empty()) {
    // A take waits for another node's checked write no longer than a third of a lease: the
    // keeper's renewals share the connection.
    a3p::storage::StoreOptions lease_options = store_options;
    lease_options.lock_timeout_ms = std::max<std::int64_t>(settings.lease_ms / 3, 100);
    auto leases = a3p::storage::OpenStore(settings.db, lease_options);
    if (!leases.ok()) Die(a3p::storage::ExplainOpenFailure(settings.db, leases.status()));
    own = std::make_shared<a3p::server::Ownership>(
        std::move(leases).value(),
        a3p::server::Ownership::Options{settings.node, settings.node_url,
                                        std::chrono::milliseconds(settings.lease_ms)});
    writer = a3p::storage::MakeFencedStore(std::move(writer), own->Fence());
  }
  auto service = a3p::server::Service::Open(std::move(writer), settings.service, own);
  if (!service.ok()) Die(a3p::storage::ExplainOpenFailure(settings.db, service.status()));
  if (settings.rebuild) {
    if (a3p::Status s = (*service)->Rebuild(); !s.ok()) Die("rebuild failed: " + s.ToString());
    std::fprintf(stderr, "a3pd: rebuilt every table from the outcome log\n");
  }

  std::unique_ptr<a3p::server::Auth> auth = Tokens(settings);
  std::string new_token;
  if (settings.new_admin_token) {
    auto made = auth->Create("admin", "made by --new-admin-token");
    if (!made.ok()) Die("cannot make an admin token: " + made.status().ToString());
    new_token = made->second;
  }
  if (own) {  // the other nodes make and revoke tokens too
    auto follow = a3p::storage::TokenStore::Open(settings.db);
    if (!follow.ok()) Die("cannot open the tokens a second time: " + follow.status().ToString());
    auth->Follow(std::move(follow).value(), std::chrono::seconds(1));
  }
  const a3p::server::HttpOptions& http = settings.http;
  if (!a3p::server::IsLoopback(http.host) && !settings.insecure_no_auth && !auth->enforced()) {
    Die("refusing to serve " + settings.listen +
        " with no token: anyone who reaches it could write. Give --new-admin-token or "
        "--admin-token-file FILE (docs/ops.md, \"Securing a3pd\"), or --insecure-no-auth");
  }
  a3p::server::HttpServer server(service->get(), http, auth.get());
  const a3p::StatusOr<int> port = server.Bind();
  if (!port.ok()) {
    service->reset();  // closes the database before a file it made is removed
    Die(port.status().message());
  }
  g_made_db.clear();  // serving: the database is the operator's now
  // A node of a cluster: its streams of changes show the other nodes', as theirs show its own.
  std::unique_ptr<a3p::server::ChangeRelay> relay;
  if (own) {
    auto tell = a3p::storage::OpenStore(settings.db, store_options);
    auto hear = a3p::storage::OpenStore(settings.db, store_options);
    if (!tell.ok() || !hear.ok()) {
      Die("cannot open the change relay's connections: " +
          (tell.ok() ? hear.status() : tell.status()).ToString());
    }
    relay = std::make_unique<a3p::server::ChangeRelay>(
        std::move(tell).value(), std::move(hear).value(), settings.node, &(*service)->changes());
  }
  const bool v6 = http.host.find(':') != std::string::npos;  // printed as [::1]:PORT
  if (own && settings.node_url.empty()) {
    own->SetUrl("http://" + std::string(v6 ? "[" : "") + http.host + (v6 ? "]" : "") + ":" +
                std::to_string(*port));
  }
  std::atomic<bool> stopped{false};
  std::thread waiter([&] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    // A signal can come before Run() has started listening, when Stop() has nothing to stop yet:
    // ask again until Run() returns.
    while (!stopped.load()) {
      server.Stop();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  std::printf("listening on %s%s%s:%d%s\n", v6 ? "[" : "", http.host.c_str(), v6 ? "]" : "", *port,
              server.tls() ? " (https)" : "");
  // On stdout, not in the log (stderr): shown this once.
  if (!new_token.empty()) std::printf("admin token (shown once, keep it): %s\n", new_token.c_str());
  std::fflush(stdout);
  if (settings.address_file) WriteAddress(*settings.address_file, http.host, *port, server.tls());
  const a3p::Status run = server.Run();
  stopped = true;
  // Run returned: either a signal stopped it, or the listener failed (then wake the waiter).
  if (run.ok()) {
    waiter.join();
  } else {
    pthread_kill(waiter.native_handle(), SIGTERM);
    waiter.join();
  }
  relay.reset();     // it reads the service's feed
  service->reset();  // drains the writer, writes snapshots, closes the database
  if (settings.address_file) std::remove(settings.address_file->c_str());
  if (!run.ok()) Die(run.ToString());
  return 0;
}
