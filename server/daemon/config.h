// a3pd's settings. Every default is defined once, in the option structs of the layer it
// configures (HttpOptions, Limits, ServiceOptions, StoreOptions) and the members below; the
// command line (server/daemon/main.cc, CLI11) is built on these values, so `a3pd --help` prints
// them.
//
// Precedence: a flag, then the environment (A3P_ and the flag's name: server/daemon/options.h),
// then
// --config FILE (a JSON object), then the default.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/http/http_server.h"
#include "server/service/service.h"
#include "storage/store.h"

namespace a3p::server {

struct DaemonSettings {
  std::string listen = "127.0.0.1:7433";  // HOST:PORT; port 0 picks a free one
  std::string db = "./a3p.db";
  std::optional<std::string> config;  // --config FILE
  bool rebuild = false;
  std::optional<std::string> restore;       // --restore BACKUP: copy it to `db`, then exit
  std::optional<std::string> address_file;  // where to write the URL once listening
  // Tokens (server/service/auth.h, docs/ops.md "Securing a3pd").
  std::optional<std::string> admin_token_file;  // a secret to adopt as an admin token
  std::vector<std::string> token_files;         // ROLE=FILE: secrets to adopt with their role
  bool new_admin_token = false;                 // make one and print it once
  bool insecure_no_auth = false;                // never ask for tokens, on any address
  // A node of a cluster (docs/ops.md, "Running a cluster"): its name (empty: a daemon alone),
  // where the other nodes reach it (empty: http://HOST:PORT of --listen, once bound), and how
  // long its task leases last unrenewed.
  std::string node;
  std::string node_url;
  std::int64_t lease_ms = 10'000;
  HttpOptions http;
  ServiceOptions service;
  storage::StoreOptions store;
};

// --report-id-days and --log-retention: at most a century (kept in seconds, 32-bit), as seconds.
inline constexpr double kMaxDays = 36500;
inline std::uint32_t DaysInSeconds(double days) {
  return static_cast<std::uint32_t>(days * 86400.0 + 0.5);
}

// --lease-ms: at least a few renewal round trips (renewed every third of it), at most what a
// dead node may hold its tasks for.
inline constexpr std::int64_t kMinLeaseMs = 500;
inline constexpr std::int64_t kMaxLeaseMs = 600'000;

// The most --cache-mb may ask for: 64 GiB is past any a3pd's working set, and a region larger
// than the machine's memory would only be refused at start.
inline constexpr std::int64_t kMaxCacheMb = 65536;

// Applies a config file's JSON object to `s` (its keys: the flags' names without dashes, with
// log_requests the inverse of --no-request-log), skipping the keys for which `given(key)` says a
// flag or the environment set them already. The reason when the file is not valid (not an
// object, an unknown key, a value of the wrong type).
std::optional<std::string> ApplyConfigFile(std::string_view text,
                                           const std::function<bool(std::string_view)>& given,
                                           DaemonSettings* s);

// Checks the merged settings; the reason when they are not valid.
std::optional<std::string> CheckSettings(const DaemonSettings& s);

// "ROLE=FILE" of --token-file split; false when it is not that shape.
bool SplitTokenFile(const std::string& spec, std::string* role, std::string* file);

// Whether `o` is an origin a browser sends (scheme://host[:port]) or "*".
bool ValidOrigin(std::string_view o);

// Whether HOST is a loopback address (127.0.0.0/8, ::1, localhost): only such a daemon may run
// without a token.
bool IsLoopback(const std::string& host);

// Splits HOST:PORT ([v6]:PORT too); false when it is not that.
bool SplitListen(const std::string& listen, std::string* host, int* port);

}  // namespace a3p::server
