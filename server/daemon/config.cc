#include "server/daemon/config.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>

#include "server/service/auth.h"

namespace a3p::server {

std::optional<std::string> ApplyConfigFile(std::string_view text,
                                           const std::function<bool(std::string_view)>& given,
                                           DaemonSettings* s) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return "the config file must be a JSON object";
  for (const auto& item : j.items()) {
    // Named copies, not structured bindings: lambdas below use them (clang 14 cannot capture
    // structured bindings).
    const std::string& k = item.key();
    const nlohmann::json& v = item.value();
    const std::string at = "/" + k;
    auto str = [&](std::string* f) -> std::optional<std::string> {
      if (!v.is_string()) return at + " must be a string";
      if (!given(k)) *f = v.get<std::string>();
      return std::nullopt;
    };
    auto positive = [&](auto* f) -> std::optional<std::string> {
      if (!v.is_number_integer() || v.get<std::int64_t>() <= 0)
        return at + " must be a positive integer";
      if (!given(k)) *f = static_cast<std::remove_reference_t<decltype(*f)>>(v.get<std::int64_t>());
      return std::nullopt;
    };
    std::optional<std::string> e;
    if (k == "listen") {
      e = str(&s->listen);
    } else if (k == "db") {
      e = str(&s->db);
    } else if (k == "durability") {
      e = str(&s->store.durability);
    } else if (k == "threads") {
      e = positive(&s->http.transport.threads);
    } else if (k == "max_connections") {
      e = positive(&s->http.transport.max_connections);
    } else if (k == "max_connections_per_client") {
      if (!v.is_number_integer() || v.get<std::int64_t>() < 0)
        return at + " must be an integer >= 0";
      if (!given(k)) s->http.transport.max_per_client = v.get<int>();
    } else if (k == "metrics_tasks") {
      if (!v.is_number_integer() || v.get<std::int64_t>() < 0)
        return at + " must be an integer >= 0";
      if (!given(k)) s->http.limits.metrics_tasks = v.get<std::size_t>();
    } else if (k == "query_budget") {
      if (!v.is_number() || v.get<double>() <= 0)
        return at + " must be a positive number of seconds";
      if (!given(k)) s->http.query_budget = v.get<double>();
    } else if (k == "header_timeout" || k == "body_timeout") {
      if (!v.is_number() || v.get<double>() <= 0)
        return at + " must be a positive number of seconds";
      if (!given(k))
        (k == "header_timeout" ? s->http.transport.header_timeout
                               : s->http.transport.body_timeout) = v.get<double>();
    } else if (k == "tls_cert") {
      e = str(&s->http.transport.tls_cert);
    } else if (k == "tls_key") {
      e = str(&s->http.transport.tls_key);
    } else if (k == "max_body") {
      e = positive(&s->http.limits.max_body);
    } else if (k == "report_id_days" || k == "log_retention") {
      if (!v.is_number() || v.get<double>() < 0 || v.get<double>() > kMaxDays)
        return at + " must be a number of days in [0, " + std::to_string(int(kMaxDays)) + "]";
      if (!given(k))
        (k == "log_retention" ? s->service.log_retention_s : s->service.report_id_window_s) =
            DaysInSeconds(v.get<double>());
    } else if (k == "node") {
      e = str(&s->node);
    } else if (k == "node_url") {
      e = str(&s->node_url);
    } else if (k == "lease_ms") {
      if (!v.is_number_integer() || v.get<std::int64_t>() < kMinLeaseMs ||
          v.get<std::int64_t>() > kMaxLeaseMs)
        return at + " must be a whole number of milliseconds in [" + std::to_string(kMinLeaseMs) +
               ", " + std::to_string(kMaxLeaseMs) + "]";
      if (!given(k)) s->lease_ms = v.get<std::int64_t>();
    } else if (k == "cache_mb") {
      if (!v.is_number_integer() || v.get<std::int64_t>() < 1 ||
          v.get<std::int64_t>() > kMaxCacheMb)
        return at + " must be a whole number of megabytes in [1, " + std::to_string(kMaxCacheMb) +
               "]";
      if (!given(k)) s->store.cache_mb = v.get<std::int64_t>();
    } else if (k == "snapshot_every") {
      e = positive(&s->service.snapshot_every);
    } else if (k == "max_tasks_per_robot") {
      e = positive(&s->service.max_tasks_per_robot);
    } else if (k == "max_states_per_task") {
      e = positive(&s->service.max_states_per_task);
    } else if (k == "max_batch") {
      e = positive(&s->http.limits.max_batch);
    } else if (k == "max_event_streams") {
      e = positive(&s->http.limits.max_event_streams);
    } else if (k == "cors_origin") {
      if (!v.is_array()) return at + " must be an array of origins";
      std::vector<std::string> origins;
      for (const nlohmann::json& o : v) {
        if (!o.is_string()) return at + " must be an array of origins";
        origins.push_back(o.get<std::string>());
      }
      if (!given(k)) s->http.cors_origins = std::move(origins);
    } else if (k == "address_file") {
      std::string f;
      e = str(&f);
      if (!e && !given(k)) s->address_file = f;
    } else if (k == "admin_token_file") {
      std::string f;
      e = str(&f);
      if (!e && !given(k)) s->admin_token_file = f;
    } else if (k == "token_file") {
      if (!v.is_array()) return at + " must be an array of \"ROLE=FILE\" strings";
      std::vector<std::string> specs;
      for (const nlohmann::json& o : v) {
        if (!o.is_string()) return at + " must be an array of \"ROLE=FILE\" strings";
        specs.push_back(o.get<std::string>());
      }
      if (!given(k)) s->token_files = std::move(specs);
    } else if (k == "insecure_no_auth") {
      if (!v.is_boolean()) return at + " must be true or false";
      if (!given(k)) s->insecure_no_auth = v.get<bool>();
    } else if (k == "log_requests") {
      if (!v.is_boolean()) return at + " must be true or false";
      if (!given(k)) s->http.log_requests = v.get<bool>();
    } else {
      e = at + " is not a known setting";
    }
    if (e) return e;
  }
  return std::nullopt;
}

std::optional<std::string> CheckSettings(const DaemonSettings& s) {
  std::string host;
  int port = 0;
  if (!SplitListen(s.listen, &host, &port))
    return "--listen needs HOST:PORT, got '" + s.listen + "'";
  if (s.store.durability != "normal" && s.store.durability != "full")
    return "--durability is normal or full";
  if (s.http.transport.tls_cert.empty() != s.http.transport.tls_key.empty())
    return "--tls-cert and --tls-key go together";
  // Files are read after the database is open: say now when one cannot be.
  auto unreadable = [](const std::string& flag,
                       const std::string& file) -> std::optional<std::string> {
    if (file.empty() || ::access(file.c_str(), R_OK) == 0) return std::nullopt;
    return flag + " " + file + ": " + std::strerror(errno);
  };
  if (auto e = unreadable("--tls-cert", s.http.transport.tls_cert)) return e;
  if (auto e = unreadable("--tls-key", s.http.transport.tls_key)) return e;
  if (s.admin_token_file) {
    if (auto e = unreadable("--admin-token-file", *s.admin_token_file)) return e;
  }
  for (const std::string& spec : s.token_files) {
    std::string role, file;
    if (!SplitTokenFile(spec, &role, &file)) {
      return "--token-file takes ROLE=FILE (reader=/run/secrets/reader), got '" + spec + "'";
    }
    if (!ParseRole(role)) {
      return "--token-file " + spec + ": the role must be admin, reader or robot:ID";
    }
    if (auto e = unreadable("--token-file", file)) return e;
  }
  if (!s.node.empty()) {
    const bool named =
        s.node.size() <= 64 && std::all_of(s.node.begin(), s.node.end(), [](char c) {
          return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.';
        });
    if (!named) return "--node takes a name of at most 64 letters, digits, '-', '_' and '.'";
    if (!storage::IsPostgres(s.db))
      return "--node makes a node of a cluster, whose nodes share one PostgreSQL database: --db "
             "must be a PostgreSQL connection string";
    if (s.rebuild)
      return "--rebuild rewrites every task's derived data: run it without --node, with the "
             "cluster stopped";
    if (!s.http.transport.tls_cert.empty())
      return "--node with --tls-cert: the nodes of a cluster speak plain HTTP to each other; "
             "serve TLS at the edge in front of them, and keep the nodes on their own network";
    if (!s.node_url.empty() && !s.node_url.starts_with("http://"))
      return "--node-url takes http://HOST:PORT (the nodes speak plain HTTP to each other, on "
             "their own network), got '" +
             s.node_url + "'";
    if (s.node_url.empty() && (host == "0.0.0.0" || host == "::"))
      return "--node needs --node-url when --listen is " + s.listen +
             ": the other nodes cannot reach a wildcard address";
  } else if (!s.node_url.empty()) {
    return "--node-url goes with --node";
  }
  for (const std::string& o : s.http.cors_origins) {
    if (!ValidOrigin(o))
      return "--cors-origin takes SCHEME://HOST[:PORT] (no path, no trailing /) or *, got '" + o +
             "'";
  }
  return std::nullopt;
}

bool SplitTokenFile(const std::string& spec, std::string* role, std::string* file) {
  const std::size_t eq = spec.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size()) return false;
  *role = spec.substr(0, eq);
  *file = spec.substr(eq + 1);
  return true;
}

bool ValidOrigin(std::string_view o) {
  if (o == "*") return true;
  const std::size_t scheme = o.find("://");
  if (scheme == std::string_view::npos || scheme == 0) return false;
  const std::string_view rest = o.substr(scheme + 3);
  if (rest.empty()) return false;
  for (const char c : rest) {
    if (c == '/' || c == '?' || c == '#' || c == ' ' || c == '*') return false;
  }
  return true;
}

bool IsLoopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

bool SplitListen(const std::string& listen, std::string* host, int* port) {
  const auto colon = listen.rfind(':');
  if (colon == std::string::npos || colon == 0) return false;
  *host = listen.substr(0, colon);
  if (host->size() > 2 && host->front() == '[' && host->back() == ']')
    *host = host->substr(1, host->size() - 2);
  char* end = nullptr;
  const long p = std::strtol(listen.c_str() + colon + 1, &end, 10);
  if (end == listen.c_str() + colon + 1 || *end != '\0' || p < 0 || p > 65535) return false;
  *port = static_cast<int>(p);
  return true;
}

}  // namespace a3p::server
