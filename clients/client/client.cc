#include "a3p/client.h"

#include <httplib.h>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>
#include <unordered_map>

#include "a3p/errors.h"

namespace a3p::client {
namespace {

using nlohmann::json;

std::atomic<std::uint64_t> g_next_id{1};

// What went wrong on the way, in words a person can act on.
std::string TransportError(httplib::Error e) {
  switch (e) {
    case httplib::Error::Connection:
      return "connection refused or no route (is a3pd running there? --server, A3P_SERVER)";
    case httplib::Error::ConnectionTimeout:
      return "connection timed out";
    case httplib::Error::Read:
      return "the connection closed before the answer";
    case httplib::Error::Write:
      return "the connection closed while sending";
    case httplib::Error::SSLConnection:
      return "TLS handshake failed (an http:// daemon, or a TLS version it refuses?)";
    case httplib::Error::SSLServerVerification:
      return "the daemon's certificate is not trusted (--ca-file, A3P_CA_FILE)";
    default:
      return httplib::to_string(e);
  }
}

Status FromAnswer(const httplib::Result& r, const std::string& url,
                  const std::function<void(int, const std::string&)>& on_problem) {
  if (!r) return UnavailableError("cannot reach " + url + ": " + TransportError(r.error()));
  if (r->status >= 200 && r->status < 300) return OkStatus();
  if (on_problem) on_problem(r->status, r->body);
  const json p = json::parse(r->body, nullptr, false);
  std::string msg = "HTTP " + std::to_string(r->status);
  std::string code;
  if (p.is_object()) {
    if (p.contains("detail") && p["detail"].is_string()) msg = p["detail"].get<std::string>();
    if (p.contains("code") && p["code"].is_string()) code = p["code"].get<std::string>();
    if (p.contains("errors") && p["errors"].is_array() && !p["errors"].empty()) {
      const json& e = p["errors"][0];
      if (e.contains("pointer") && e.contains("message")) {
        const std::string detail =
            e["pointer"].get<std::string>() + " " + e["message"].get<std::string>();
        if (msg.find(detail) == std::string::npos) msg += " (" + detail + ")";
      }
    }
  }
  return {StatusCodeOfAnswer(code, r->status), msg};
}

json OutcomeJson(const Outcome& o) {
  json j = {{"state", o.state}, {"duration", o.duration}};
  if (o.approach) j["approach"] = *o.approach;
  if (o.report_id) j["report_id"] = *o.report_id;
  if (o.episode) j["episode"] = *o.episode;
  if (o.next_state) j["next_state"] = *o.next_state;
  if (o.end) j["end"] = true;
  if (o.at) j["at"] = *o.at;
  return j;
}

IngestAck AckOf(const json& j) {
  IngestAck a;
  a.accepted = j.value("accepted", 0);
  a.duplicates = j.value("duplicates", 0);
  for (const json& e : j.value("events", json::array())) {
    a.events.push_back({e.value("kind", ""), e.value("state", ""), e.value("approach", ""),
                        e.value("mean", 0.0), e.value("entries", 0)});
  }
  return a;
}

}  // namespace

std::string TaskPath(const std::string& robot, const std::string& task, const std::string& tail) {
  return "/v1/robots/" + UrlEncode(robot) + "/tasks/" + UrlEncode(task) + tail;
}

std::string QueryNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string UrlEncode(const std::string& s) {
  static const char* kHex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : s) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

const PairView* TableView::Find(const std::string& state, const std::string& approach) const {
  for (const StateView& s : states) {
    if (s.state != state) continue;
    for (const PairView& p : s.approaches) {
      if (p.approach == approach) return &p;
    }
  }
  return nullptr;
}

struct Client::Impl {
  std::uint64_t id = g_next_id++;
  std::string scheme = "http";
  std::string host;
  int port = 7433;

  httplib::Client& Http(const ClientOptions& o) {
    thread_local std::unordered_map<std::uint64_t, std::unique_ptr<httplib::Client>> clients;
    auto& c = clients[id];
    if (!c) {
      c = std::make_unique<httplib::Client>(scheme + "://" + host + ":" + std::to_string(port));
      if (scheme == "https") {
        const bool loopback =
            host == "localhost" || host == "::1" || host == "[::1]" || host.rfind("127.", 0) == 0;
        c->enable_server_certificate_verification(!(o.loopback_unverified && loopback));
        if (!o.ca_file.empty()) c->set_ca_cert_path(o.ca_file.c_str());
      }
      c->set_keep_alive(true);
      c->set_tcp_nodelay(true);
      const auto secs = static_cast<time_t>(o.timeout_seconds);
      const auto usecs = static_cast<time_t>((o.timeout_seconds - static_cast<double>(secs)) * 1e6);
      c->set_connection_timeout(secs, usecs);
      c->set_read_timeout(secs, usecs);
      c->set_write_timeout(secs, usecs);
    }
    // Every call: set_token may have changed it (an empty token sends none).
    c->set_bearer_token_auth(o.token.c_str());
    return *c;
  }

  std::string Url() const { return scheme + "://" + host + ":" + std::to_string(port); }
  Status Answer(const ClientOptions& o, const httplib::Result& r) const {
    return FromAnswer(r, Url(), o.on_problem);
  }

  // Runs `call` and retries transport failures when `retry` (answers, even errors, are final).
  httplib::Result Call(const ClientOptions& o, bool retry,
                       const std::function<httplib::Result(httplib::Client&)>& call) {
    double backoff = o.backoff_seconds;
    for (int attempt = 0;; ++attempt) {
      httplib::Result r = call(Http(o));
      if (r || !retry || attempt >= o.retries) return r;
      std::this_thread::sleep_for(std::chrono::duration<double>(backoff));
      backoff *= 2;
    }
  }
};

Client::Client(ClientOptions options)
    : options_(std::move(options)), impl_(std::make_unique<Impl>()) {
  std::string s = options_.server;
  if (s.rfind("https://", 0) == 0) {
    impl_->scheme = "https";
    impl_->port = 443;
    s = s.substr(8);
  } else if (s.rfind("http://", 0) == 0) {
    s = s.substr(7);
  }
  while (!s.empty() && s.back() == '/') s.pop_back();
  const auto colon = s.rfind(':');
  impl_->host = colon == std::string::npos ? s : s.substr(0, colon);
  if (colon != std::string::npos) impl_->port = std::atoi(s.c_str() + colon + 1);
}

Client::~Client() = default;

Status Client::Health() {
  return impl_->Answer(
      options_, impl_->Call(options_, true, [](httplib::Client& c) { return c.Get("/readyz"); }));
}

StatusOr<IngestAck> Client::Report(const std::string& robot, const std::string& task,
                                   const std::vector<Outcome>& outcomes) {
  json list = json::array();
  bool idempotent = true;
  for (const Outcome& o : outcomes) {
    list.push_back(OutcomeJson(o));
    idempotent &= o.report_id.has_value();
  }
  const std::string body = json{{"outcomes", std::move(list)}}.dump();
  const std::string path = TaskPath(robot, task, "/outcomes");
  httplib::Result r = impl_->Call(options_, idempotent, [&](httplib::Client& c) {
    return c.Post(path.c_str(), body, "application/json");
  });
  if (Status s = impl_->Answer(options_, r); !s.ok()) return s;
  IngestAck ack = AckOf(json::parse(r->body, nullptr, false));
  ack.json = r->body;
  return ack;
}

StatusOr<IngestAck> Client::ReportEpisode(const std::string& robot, const std::string& task,
                                          const std::string& episode,
                                          const std::vector<Outcome>& steps) {
  json list = json::array();
  bool idempotent = true;
  for (const Outcome& o : steps) {
    json j = {{"state", o.state}, {"duration", o.duration}};
    if (o.approach) j["approach"] = *o.approach;
    if (o.report_id) j["report_id"] = *o.report_id;
    if (o.at) j["at"] = *o.at;
    idempotent &= o.report_id.has_value();
    list.push_back(std::move(j));
  }
  const std::string body = json{{"episode", episode}, {"steps", std::move(list)}}.dump();
  const std::string path = TaskPath(robot, task, "/episodes");
  httplib::Result r = impl_->Call(options_, idempotent, [&](httplib::Client& c) {
    return c.Post(path.c_str(), body, "application/json");
  });
  if (Status s = impl_->Answer(options_, r); !s.ok()) return s;
  IngestAck ack = AckOf(json::parse(r->body, nullptr, false));
  ack.json = r->body;
  return ack;
}

Status Client::PutDefinition(const std::string& robot, const std::string& task,
                             const std::string& definition_json) {
  const std::string path = TaskPath(robot, task);
  return impl_->Answer(options_, impl_->Call(options_, true, [&](httplib::Client& c) {
    return c.Put(path.c_str(), definition_json, "application/json");
  }));
}

Status Client::DeleteTask(const std::string& robot, const std::string& task) {
  const std::string path = TaskPath(robot, task);
  return impl_->Answer(options_, impl_->Call(options_, true, [&](httplib::Client& c) {
    return c.Delete(path.c_str());
  }));
}

StatusOr<std::string> Client::CreateToken(const std::string& role, const std::string& name) {
  const std::string body = json{{"role", role}, {"name", name}}.dump();
  // Not retried: a retry after a lost answer would make a second token.
  httplib::Result r = impl_->Call(options_, false, [&](httplib::Client& c) {
    return c.Post("/v1/tokens", body, "application/json");
  });
  if (Status s = impl_->Answer(options_, r); !s.ok()) return s;
  return r->body;
}

StatusOr<std::string> Client::ListTokens() { return GetJson("/v1/tokens"); }

Status Client::RevokeToken(const std::string& id) {
  const std::string path = "/v1/tokens/" + id;
  return impl_->Answer(options_, impl_->Call(options_, true, [&](httplib::Client& c) {
    return c.Delete(path.c_str());
  }));
}

StatusOr<std::string> Client::GetJson(const std::string& path) {
  httplib::Result r =
      impl_->Call(options_, true, [&](httplib::Client& c) { return c.Get(path.c_str()); });
  if (Status s = impl_->Answer(options_, r); !s.ok()) return s;
  return r->body;
}

StatusOr<ImportAnswer> Client::Import(
    const std::string& path, const std::string& content_type, const ImportOptions& options,
    const std::function<void(std::uint64_t, std::uint64_t)>& progress) {
  auto in = std::make_shared<std::ifstream>(path, std::ios::binary);
  if (!*in) return NotFoundError("cannot open " + path);
  in->seekg(0, std::ios::end);
  const auto size = static_cast<std::uint64_t>(in->tellg());
  in->seekg(0);
  BodySource body{[in](char* buf, std::size_t n) {
                    in->read(buf, static_cast<std::streamsize>(n));
                    return static_cast<std::size_t>(in->gcount());
                  },
                  size};
  return Import(std::move(body), content_type, options, progress);
}

StatusOr<ImportAnswer> Client::Import(
    BodySource body, const std::string& content_type, const ImportOptions& options,
    const std::function<void(std::uint64_t, std::uint64_t)>& progress) {
  httplib::Client& c = impl_->Http(options_);
  c.set_read_timeout(3600, 0);
  c.set_write_timeout(3600, 0);
  std::string path = "/v1/import?mode=" + UrlEncode(options.mode);
  if (!options.source.empty()) path += "&source=" + UrlEncode(options.source);
  if (!options.columns.empty()) path += "&columns=" + UrlEncode(options.columns);
  const std::uint64_t total = body.size.value_or(0);
  std::uint64_t sent = 0;
  std::vector<char> buf(1 << 16);
  // Sequential reads: httplib asks for the body in order, once (no retry of a stream).
  auto next = [&](httplib::DataSink& sink) {
    const std::size_t n = body.read(buf.data(), buf.size());
    if (n == 0) return false;
    sent += n;
    if (progress) progress(sent, total);
    return sink.write(buf.data(), n);
  };
  httplib::Result r = body.size ? c.Post(
                                      path.c_str(), static_cast<std::size_t>(*body.size),
                                      [&](std::size_t, std::size_t, httplib::DataSink& sink) {
                                        if (!next(sink) && sent < total)
                                          return false;  // the file shrank
                                        return true;
                                      },
                                      content_type.c_str())
                                : c.Post(
                                      path.c_str(),
                                      [&](std::size_t, httplib::DataSink& sink) {
                                        if (!next(sink)) sink.done();
                                        return true;
                                      },
                                      content_type.c_str());
  if (Status s = impl_->Answer(options_, r); !s.ok()) return s;
  const json j = json::parse(r->body, nullptr, false);
  ImportAnswer a;
  a.rows = j.value("rows", 0);
  a.accepted = j.value("accepted", 0);
  a.duplicates = j.value("duplicates", 0);
  a.rejected_count = j.value("rejected_count", 0);
  a.episodes_refused = j.value("episodes_refused", 0);
  a.episode_rows_refused = j.value("episode_rows_refused", 0);
  a.unkeyed = j.value("unkeyed", 0);
  for (const json& col : j.value("ignored_columns", json::array()))
    a.ignored_columns.push_back(col.get<std::string>());
  for (const json& x : j.value("rejected", json::array())) {
    a.rejected.push_back({x.value("line", 0), x.value("field", ""), x.value("reason", "")});
  }
  a.json = r->body;
  return a;
}

StatusOr<std::string> Client::Send(const std::string& method, const std::string& path,
                                   const std::string& body, const std::string& content_type) {
  // Only reads and deletes are retried: a write whose answer was lost may have been applied.
  const bool retry = method == "GET" || method == "DELETE";
  httplib::Result r = impl_->Call(options_, retry, [&](httplib::Client& c) {
    if (method == "GET") return c.Get(path.c_str());
    if (method == "DELETE") return c.Delete(path.c_str());
    if (method == "PUT") return c.Put(path.c_str(), body, content_type.c_str());
    return c.Post(path.c_str(), body, content_type.c_str());
  });
  if (Status s = impl_->Answer(options_, r); !s.ok()) return s;
  return r->body;
}

}  // namespace a3p::client

namespace a3p::client {

StatusOr<BackupAnswer> Client::Backup(const std::string& out,
                                      const std::function<void(std::uint64_t)>& progress) {
  if (std::ifstream(out).good()) {
    return FailedPreconditionError(out + " exists: a backup never overwrites a file");
  }
  const std::string part = out + ".part";
  std::FILE* f = std::fopen(part.c_str(), "wb");
  if (f == nullptr) return FailedPreconditionError("cannot write " + part);
  httplib::Client& c = impl_->Http(options_);
  c.set_read_timeout(3600, 0);  // the copy of a large database is made before the first byte
  std::uint64_t got = 0;
  bool written = true;
  int status = 0;
  std::string refusal;  // the body of an answer that is not the copy (a problem)
  // Not retried: a second attempt would copy the database again from the start.
  httplib::Result r = c.Get(
      "/v1/backup",
      [&](const httplib::Response& res) {
        status = res.status;
        return true;
      },
      [&](const char* data, std::size_t n) {
        if (status != 200) {
          if (refusal.size() < (1 << 16)) refusal.append(data, n);
          return true;
        }
        written = std::fwrite(data, 1, n, f) == n;
        got += n;
        if (progress) progress(got);
        return written;
      });
  if (r && status != 200) r.value().body = std::move(refusal);  // the problem, for Answer()
  const bool synced = std::fflush(f) == 0 && ::fsync(fileno(f)) == 0;
  std::fclose(f);
  auto fail = [&](Status s) {
    std::remove(part.c_str());
    return s;
  };
  if (Status s = impl_->Answer(options_, r); !s.ok()) return fail(s);
  if (!written || !synced) return fail(InternalError("cannot write " + part));
  BackupAnswer a;
  a.bytes = std::atoll(r->get_header_value("A3p-Backup-Bytes").c_str());
  a.last_log_id = std::atoll(r->get_header_value("A3p-Backup-Last-Log-Id").c_str());
  a.steps = std::atoll(r->get_header_value("A3p-Backup-Steps").c_str());
  if (static_cast<std::uint64_t>(a.bytes) != got) {
    return fail(UnavailableError("the backup was cut short: " + std::to_string(got) + " of " +
                                 std::to_string(a.bytes) + " bytes (see the daemon's log)"));
  }
  if (std::rename(part.c_str(), out.c_str()) != 0) {
    return fail(InternalError("cannot rename " + part + " to " + out));
  }
  return a;
}

}  // namespace a3p::client
