#include "server/http/browser.h"

#include <zlib.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <mutex>
#include <optional>

#include "server/http/dashboard_assets.h"

namespace a3p::server {
namespace {

std::string_view Trimmed(std::string_view s) {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
  return s;
}

// Whether `pred` holds for an item of a comma-separated header list (items trimmed).
template <typename Pred>
bool AnyItem(std::string_view list, Pred pred) {
  for (std::size_t at = 0; at < list.size();) {
    const std::size_t end = std::min(list.find(',', at), list.size());
    if (pred(Trimmed(list.substr(at, end - at)))) return true;
    at = end + 1;
  }
  return false;
}

// Whether an If-None-Match list (`"a", W/"b"` or `*`) names `etag` (weak comparison, RFC 9110),
// in either representation (gzip or not): a 304 carries neither.
bool Matches(std::string_view list, std::string_view etag) {
  if (list == "*") return true;
  const std::string gz = std::string(etag.substr(0, etag.size() - 1)) + "-gz\"";
  return AnyItem(list, [&](std::string_view one) {
    if (one.substr(0, 2) == "W/") one.remove_prefix(2);
    return one == etag || one == gz;
  });
}

// Whether an Accept-Encoding list takes gzip (and does not refuse it with q=0).
bool TakesGzip(std::string_view accept) {
  std::optional<bool> verdict;
  AnyItem(accept, [&](std::string_view one) {
    const std::size_t semi = one.find(';');
    const std::string_view name = Trimmed(one.substr(0, semi));
    if (name != "gzip" && name != "x-gzip" && name != "*") return false;
    const std::string_view q = semi == std::string_view::npos ? "" : Trimmed(one.substr(semi + 1));
    verdict = !(q == "q=0" || q == "q=0.0" || q == "q=0.00" || q == "q=0.000");
    return true;
  });
  return verdict.value_or(false);
}

std::string Gzip(std::string_view in, int level) {
  z_stream z{};
  if (deflateInit2(&z, level, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) return {};
  std::string out(deflateBound(&z, static_cast<uLong>(in.size())) + 32, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  z.avail_in = static_cast<uInt>(in.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  const int rc = deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  return rc == Z_STREAM_END ? out : std::string();
}

bool Compressible(std::string_view type) {
  return type.rfind("application/json", 0) == 0 || type.rfind("application/problem+json", 0) == 0 ||
         type.rfind("text/", 0) == 0 || type.rfind("image/svg", 0) == 0;
}

}  // namespace

void Compress(std::string_view accept_encoding, Reply& r) {
  if (r.body.size() < 1024 || r.stream || !Compressible(r.type) || !TakesGzip(accept_encoding))
    return;
  std::string gz;
  if (r.asset) {
    // The dashboard's files are fixed: compressed once, as small as gzip makes them.
    static std::mutex mu;
    static std::map<std::string, std::string> done;
    std::lock_guard<std::mutex> l(mu);
    auto it = done.find(r.body);
    if (it == done.end()) it = done.emplace(r.body, Gzip(r.body, 9)).first;
    gz = it->second;
  } else {
    gz = Gzip(r.body, 1);
  }
  if (gz.empty() || gz.size() >= r.body.size()) return;
  r.body = std::move(gz);
  r.headers.emplace_back("Content-Encoding", "gzip");
  r.headers.emplace_back("Vary", "Accept-Encoding");
  for (auto& [k, v] : r.headers) {
    if (k == "ETag" && v.size() >= 2) v.insert(v.size() - 1, "-gz");
  }
}

std::string EtagOf(std::string_view bytes) {
  std::uint64_t h = 1469598103934665603ULL;
  for (const unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[24];
  std::snprintf(buf, sizeof buf, "\"%016llx\"", static_cast<unsigned long long>(h));
  return buf;
}

std::string AllowedOrigin(const std::vector<std::string>& configured, std::string_view origin) {
  if (origin.empty()) return {};
  for (const std::string& o : configured) {
    if (o == "*" || o == origin) return std::string(origin);
  }
  return {};
}

void AddCorsHeaders(const std::string& origin, Reply& r) {
  r.headers.emplace_back("Access-Control-Allow-Origin", origin);
  r.headers.emplace_back("Vary", "Origin");
  r.headers.emplace_back("Access-Control-Expose-Headers",
                         "ETag, Retry-After, WWW-Authenticate, Location");
}

void AnswerOptions(const std::vector<std::string>& allowed, const std::string& origin, Reply& r) {
  std::string methods;
  for (const std::string& m : allowed) methods += (methods.empty() ? "" : ", ") + m;
  r.status = 204;
  r.type.clear();
  r.headers.emplace_back("Allow", methods + ", OPTIONS");
  if (origin.empty()) return;
  r.headers.emplace_back("Access-Control-Allow-Methods", methods);
  r.headers.emplace_back("Access-Control-Allow-Headers",
                         "Authorization, Content-Type, If-None-Match, Last-Event-ID");
  r.headers.emplace_back("Access-Control-Max-Age", "600");
}

void AddValidators(std::string_view if_none_match, Reply& r) {
  if (r.status >= 400 || r.no_store) {
    r.headers.emplace_back("Cache-Control", "no-store");
    return;
  }
  if (r.status != 200) return;
  const std::string etag = EtagOf(r.body);
  r.headers.emplace_back("ETag", etag);
  r.headers.emplace_back("Cache-Control", "private, no-cache");
  if (!if_none_match.empty() && Matches(if_none_match, etag)) {
    r.status = 304;
    r.body.clear();
    r.type.clear();
  }
}

bool ServeAsset(std::string_view path, std::string_view if_none_match, Reply& r) {
  if (path != "/" && path != "/index.html" && path.substr(0, 4) != "/ui/") return false;
  const dashboard::Asset* a = dashboard::Find(path == "/index.html" ? "/" : path);
  if (a == nullptr) {
    r.Problem(MakeProblem(http_errors::kNotFound,
                          dashboard::All().empty()
                              ? "this a3pd was built without its dashboard (-DA3P_DASHBOARD=OFF)"
                              : "no dashboard file " + std::string(path)));
    return true;
  }
  r.type = std::string(a->type);
  r.headers.emplace_back("ETag", std::string(a->etag));
  r.headers.emplace_back("Cache-Control", "no-cache");
  r.headers.emplace_back("X-Content-Type-Options", "nosniff");
  if (a->path == "/") {
    // The page runs only its own script, talks only to this daemon, and is never framed.
    r.headers.emplace_back("Content-Security-Policy",
                           "default-src 'none'; script-src 'self'; style-src 'self'; "
                           "img-src 'self' data:; connect-src 'self'; frame-ancestors 'none'; "
                           "base-uri 'none'; form-action 'none'");
    r.headers.emplace_back("Referrer-Policy", "no-referrer");
  }
  if (!if_none_match.empty() && Matches(if_none_match, a->etag)) {
    r.status = 304;
    r.type.clear();
    return true;
  }
  r.body = std::string(a->body);
  r.asset = true;
  return true;
}

}  // namespace a3p::server
