#include "server/http/http_server.h"

#include <httplib.h>
#include <sys/socket.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <future>
#include <map>

#include "server/http/access.h"
#include "server/http/access_log.h"
#include "server/http/answer_cache.h"
#include "server/http/answer_warmer.h"
#include "server/http/browser.h"
#include "server/http/handlers.h"
#include "server/http/metrics.h"
#include "server/http/routes.h"
#include "server/net/forward.h"
#include "server/service/auth.h"
#include "server/service/validate.h"
#include "server/wire/wire.h"

namespace a3p::server {
namespace {

using SteadyClock = std::chrono::steady_clock;

// Per-request facts for the access log and metrics (one request per thread at a time).
thread_local SteadyClock::time_point t_start;
thread_local const char* t_route = "unmatched";
thread_local std::size_t t_bytes_in = 0;

std::string MediaType(const httplib::Request& req) {
  std::string ct = req.get_header_value("Content-Type");
  ct.resize(std::min(ct.find(';'), ct.size()));
  while (!ct.empty() && ct.back() == ' ') ct.pop_back();
  for (char& c : ct) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ct;
}

// Framing a proxy could read differently from us is refused before the body is read.
std::optional<Problem> FramingProblem(const httplib::Request& req) {
  const bool te = req.has_header("Transfer-Encoding");
  if (te && req.has_header("Content-Length")) {
    return BadRequest("Content-Length and Transfer-Encoding together are refused",
                      {{"/headers/transfer-encoding", "must not come with Content-Length"}});
  }
  if (te && (req.get_header_value_count("Transfer-Encoding") > 1 ||
             req.get_header_value("Transfer-Encoding") != "chunked")) {
    return BadRequest("the only Transfer-Encoding taken is chunked",
                      {{"/headers/transfer-encoding", "must be chunked"}});
  }
  if (req.get_header_value_count("Content-Length") > 1)
    return BadRequest("Content-Length is given more than once",
                      {{"/headers/content-length", "is given more than once"}});
  return std::nullopt;
}

std::string Join(const std::vector<std::string>& v, const char* sep) {
  std::string out;
  for (const std::string& s : v) out += (out.empty() ? "" : sep) + s;
  return out;
}

// `stop`: when a streamed answer must end (the daemon stops or its client left).
void Send(Reply& r, httplib::Response& res, std::function<bool()> stop = {}) {
  // A request whose body is still on the wire cannot be followed by another on this connection.
  if (r.close) res.set_header("Connection", "close");
  for (const auto& [k, v] : r.headers) res.set_header(k, v);
  res.status = r.status;
  if (r.stream) {
    res.set_chunked_content_provider(r.type, [stream = std::move(r.stream), stop = std::move(stop)](
                                                 std::size_t, httplib::DataSink& sink) {
      Transport::Streaming();
      stream([&](std::string_view s) { return sink.write(s.data(), s.size()); },
             [&] { return (stop && stop()) || Transport::ClientGone(); });
      sink.done();
      return true;
    });
  } else if (r.type.empty()) {
    res.body.clear();
  } else {
    res.set_content(std::move(r.body), r.type.c_str());
  }
}

}  // namespace

struct HttpServer::Impl {
  Impl(Service* s, HttpOptions o, Auth* a)
      : service(s),
        auth(a),
        options(std::move(o)),
        handlers(s, &metrics, options.limits, a),
        http(options.transport) {}

  Service* service;
  Auth* auth;
  HttpOptions options;
  Metrics metrics;
  Handlers handlers;
  RouteTable routes;
  AnswerCache cache;
  Transport http;
  int listen_fd = -1;
  std::atomic<bool> stopping{false};
  std::mutex warmer_mu;
  std::unique_ptr<AnswerWarmer> warmer;  // while it serves (Run to Stop)

  // What a dashboard asks for first, computed into the caches after a change (AnswerWarmer):
  // each as the route's handler would answer it (same cache key, same version rule).
  void WarmTask(const std::string& robot, const std::string& task,
                const std::function<bool()>& cancelled) {
    static const std::multimap<std::string, std::string> kNone, kPolicy{{"risk", "1"}},
        kCurve{{"steps", "21"}};
    for (const auto& [suffix, params] :
         {std::pair{"/table", &kNone}, std::pair{"/history", &kNone},
          std::pair{"/policy", &kPolicy}, std::pair{"/risk-curve", &kCurve}}) {
      Request q;
      q.path = "/v1/robots/" + robot + "/tasks/" + task + suffix;
      const RouteTable::Match m = routes.Find("GET", q.path);
      if (m.route == nullptr || !m.route->cacheable) continue;
      const StatusOr<std::uint64_t> version = service->Version(robot, task, m.route->shows_history);
      if (!version.ok()) return;
      const std::string key = AnswerCache::Key(q.path, *params);
      if (cache.Get(key, *version)) continue;
      q.query = params;
      q.ids = m.ids;
      q.cancelled = cancelled;
      Reply reply;
      (handlers.*(m.route->handler))(q, reply);
      if (reply.status == 200 && !reply.no_store) cache.Put(key, *version, std::move(reply.body));
      if (cancelled()) return;
    }
    handlers.WarmFleet(robot, task, 1.0, cancelled);
  }

  // Everything before the handler; a refusal is answered here.
  void Dispatch(const httplib::Request& req, httplib::Response& res,
                const httplib::ContentReader* reader) {
    Reply reply;
    reply.close = reader != nullptr;  // until the body is read: a refusal leaves it on the wire
    const std::string origin = AllowedOrigin(options.cors_origins, req.get_header_value("Origin"));
    const std::string& if_none_match = req.get_header_value("If-None-Match");
    // `_` is a browser's cache-buster: never a parameter, never part of the answer.
    std::multimap<std::string, std::string> params = req.params;
    params.erase("_");
    if (req.method == "OPTIONS") {
      t_route = "options";
      const RouteTable::Match m = routes.Find(req.method, req.path);
      if (m.allowed.empty()) {
        reply.Problem(MakeProblem(http_errors::kNotFound, "no route " + req.path));
      } else {
        AnswerOptions(m.allowed, origin, reply);
      }
    } else if ((req.method == "GET" || req.method == "HEAD") &&
               ServeAsset(req.path, if_none_match, reply)) {
      t_route = "dashboard";
    } else {
      Request q;
      const Route* route = nullptr;
      if (std::optional<Problem> p = Admit(req, params, reader, &route, &q, &reply)) {
        reply.Problem(*p);
      } else if (!AnsweredElsewhere(*route, req, q, reply)) {
        Serve(*route, q, reply);
      }
      if (req.method == "GET" && !reply.stream) AddValidators(if_none_match, reply);
    }
    if (!origin.empty()) AddCorsHeaders(origin, reply);
    if (req.method != "HEAD") Compress(Transport::AcceptEncoding(), reply);
    Send(reply, res, [this] { return stopping.load(std::memory_order_relaxed); });
  }

  // Finds the route, checks the request against it and fills `q`; the problem when it is refused.
  std::optional<Problem> Admit(const httplib::Request& req,
                               const std::multimap<std::string, std::string>& params,
                               const httplib::ContentReader* reader, const Route** found,
                               Request* q, Reply* reply) {
    RouteTable::Match m = routes.Find(req.method, req.path);
    if (m.route == nullptr) {
      if (m.allowed.empty()) {
        t_route = "not_found";
        return MakeProblem(http_errors::kNotFound, "no route " + req.method + " " + req.path);
      }
      t_route = "method_not_allowed";
      reply->headers.emplace_back("Allow", Join(m.allowed, ", "));
      return MakeProblem(http_errors::kMethodNotAllowed,
                         req.method + " is not allowed on " + req.path +
                             " (allowed: " + Join(m.allowed, ", ") + ")");
    }
    const Route& route = *m.route;
    *found = m.route;
    t_route = route.pattern.data();  // the table's patterns are NUL-terminated literals
    std::vector<FieldError> errors;
    for (std::size_t i = 0; i < m.ids.size(); ++i) {
      if (!ValidId(m.ids[i])) errors.push_back({"/path/" + m.id_names[i], kIdRule});
    }
    if (!route.lenient_query) {
      for (auto it = params.begin(); it != params.end(); it = params.upper_bound(it->first)) {
        const std::string& k = it->first;
        if (std::find(route.params.begin(), route.params.end(), k) == route.params.end()) {
          errors.push_back({"/query/" + k, "is not a parameter of this route"});
        } else if (params.count(k) > 1) {
          errors.push_back({"/query/" + k, "is given more than once"});
        }
      }
    }
    if (!errors.empty()) return BadRequest(errors[0].pointer + " " + errors[0].message, errors);
    std::string_view robot;  // the robot the path names, when it names one
    for (std::size_t i = 0; i < m.id_names.size(); ++i) {
      if (m.id_names[i] == "robot") robot = m.ids[i];
    }
    if (std::optional<Problem> p =
            AuthorizeOrProblem(auth, req.get_header_value("Authorization"), route.access, robot,
                               req.method + " " + req.path, q, reply)) {
      return p;
    }
    q->cancelled = Canceller();
    q->lift_deadline = [] { Transport::Streaming(); };
    q->path = req.path;
    q->query = &params;
    if (req.has_header("Last-Event-ID")) q->last_event_id = req.get_header_value("Last-Event-ID");
    q->media_type = MediaType(req);
    q->ids = std::move(m.ids);
    if (Ownership* own = service->ownership()) {
      q->forwarded = req.has_header(kForwardedBy);
      if (!q->forwarded) {
        q->ask_peers = [this, own, authorization = req.get_header_value("Authorization")](
                           const std::string& path,
                           const std::multimap<std::string, std::string>& query) {
          return AskPeers(*own, path, query, authorization);
        };
      }
    }
    if (reader != nullptr && route.body == BodyKind::kJson) {
      if (q->media_type != "application/json") {
        return MakeProblem(http_errors::kUnsupportedMediaType, "the body must be application/json",
                           {{"/headers/content-type", "must be application/json"}});
      }
      if (std::optional<Problem> p = ReadBody(req, *reader, &q->body)) return p;
      reply->close = false;
    } else if (reader != nullptr && route.body == BodyKind::kStream) {
      q->read_body = [reader](const std::function<bool(const char*, std::size_t)>& sink) {
        return (*reader)([&](const char* data, std::size_t n) {
          t_bytes_in += n;
          return sink(data, n);
        });
      };
    }
    return std::nullopt;
  }

  // The request's give-up test: its budget ran out, its client hung up, or the daemon stops.
  // Asked often by the policy search: the clock every time, the socket every 64th.
  std::function<bool()> Canceller() {
    const auto end = SteadyClock::now() + std::chrono::duration_cast<SteadyClock::duration>(
                                              std::chrono::duration<double>(options.query_budget));
    return [this, end, calls = 0, gone = false]() mutable {
      if (gone || stopping.load(std::memory_order_relaxed) || SteadyClock::now() > end) return true;
      if (++calls % 64 == 0) gone = Transport::ClientGone();
      return gone;
    };
  }

  // On a node of a cluster, a request of one task is answered by the node that holds the task
  // (Service::Place): forwarded to it, its status, body and Retry-After becoming this answer; or
  // refused when it came forwarded already (kForwardedBy: never passed round), saying kNotHere so
  // that the forwarder forgets what it believed. True when it was answered so; false: it is this
  // node's to serve. A task that exists nowhere is this node's: its handler validates the request
  // before anything is made (Service::Ingest and PutDefinition take the new task's lease).
  static constexpr const char* kForwardedBy = "A3P-Forwarded-By";
  static constexpr const char* kNotHere = "A3P-Not-Here";
  bool AnsweredElsewhere(const Route& route, const httplib::Request& req, Request& q,
                         Reply& reply) {
    Ownership* own = service->ownership();
    if (own == nullptr || !route.pattern.starts_with("/v1/robots/{robot}/tasks/{task}")) {
      return false;
    }
    const std::string& robot = q.ids[0];
    const std::string& task = q.ids[1];
    const StatusOr<std::optional<std::string>> where = service->Place(robot, task, false);
    if (!where.ok()) {
      reply.Error(where.status());
      return true;
    }
    if (!*where) return false;
    const std::string& url = **where;
    if (req.has_header(kForwardedBy)) {
      reply.headers.emplace_back(kNotHere, "1");
      reply.Problem(MakeProblem(
          http_errors::kUnavailable,
          "task " + robot + "/" + task + " is moving between nodes of the cluster; ask again"));
      return true;
    }
    own->CountForward();
    // Who asks, and what the body is; validators stay here (the ETag is computed from the owner's
    // body, as for this node's own answers).
    Outgoing out{req.method, req.path, q.query, {{kForwardedBy, own->node()}}, &q.body};
    for (const char* h : {"Authorization", "Content-Type", "Accept"}) {
      if (req.has_header(h)) out.headers.emplace_back(h, req.get_header_value(h));
    }
    // A node paused or cut off for longer than its lease holds the task no more: waiting past
    // the lease and a query's budget gains nothing.
    const double answer_s =
        std::chrono::duration<double>(own->ttl()).count() + options.query_budget;
    std::string why;
    const std::optional<Answer> a = Forward(url, out, 1.0, answer_s, &why);
    if (!a) {
      own->ForgetNode(url);
      reply.Problem(MakeProblem(http_errors::kUnavailable,
                                "the node that holds task " + robot + "/" + task + " (" + url +
                                    ") did not answer (" + why + "); ask again"));
      return true;
    }
    if (a->Header(kNotHere) != nullptr) own->ForgetNode(url);
    reply.status = a->status;
    reply.body = a->body;
    const std::string* type = a->Header("Content-Type");
    reply.type = type != nullptr ? *type : "";
    // The owner's no-store (a random draw) holds here too; the rest of caching is this node's.
    const std::string* caching = a->Header("Cache-Control");
    reply.no_store = caching != nullptr && caching->find("no-store") != std::string::npos;
    for (const char* h : {"Retry-After", "Location", "WWW-Authenticate", "Allow"}) {
      if (const std::string* v = a->Header(h)) reply.headers.emplace_back(h, *v);
    }
    return true;
  }

  // A fleet-wide read's parts: GET `path` `query` from every other node holding tasks, at once.
  // A node spends up to a query's budget on its part (its policies), counted from when it
  // reads the request: a second more, and one that has not answered is named as missing.
  std::vector<PeerAnswer> AskPeers(Ownership& own, const std::string& path,
                                   const std::multimap<std::string, std::string>& query,
                                   const std::string& authorization) {
    const Ownership::View view = own.Cluster();
    std::vector<std::future<PeerAnswer>> asked;
    asked.reserve(view.peers.size());
    for (const auto& peer : view.peers) {
      asked.push_back(std::async(std::launch::async, [&, node = peer.first, url = peer.second] {
        Outgoing out{"GET", path, &query, {{kForwardedBy, own.node()}}, nullptr};
        if (!authorization.empty()) out.headers.emplace_back("Authorization", authorization);
        PeerAnswer p{node, url, 0, ""};
        std::string why;
        if (std::optional<Answer> a = Forward(url, out, 1.0, options.query_budget + 1.0, &why)) {
          p.status = a->status;
          p.body = std::move(a->body);
        } else {
          p.body = "did not answer (" + why + ")";
        }
        return p;
      }));
    }
    std::vector<PeerAnswer> answers;
    answers.reserve(asked.size());
    for (std::future<PeerAnswer>& f : asked) answers.push_back(f.get());
    return answers;
  }

  // The handler, or the cached answer of a pure query while its task is unchanged.
  void Serve(const Route& route, Request& q, Reply& reply) {
    std::optional<std::uint64_t> version;
    std::string key;
    if (route.cacheable) {
      if (StatusOr<std::uint64_t> v = service->Version(q.ids[0], q.ids[1], route.shows_history);
          v.ok()) {
        version = *v;
        key = AnswerCache::Key(q.path, *q.query);
        if (std::optional<std::string> hit = cache.Get(key, *version)) {
          reply.body = std::move(*hit);
          return;
        }
      }
    }
    {
      struct InFlight {  // ended however the handler leaves (it may throw)
        Metrics& m;
        ~InFlight() { m.Ended(); }
      } in_flight{metrics};
      metrics.Began();
      (handlers.*route.handler)(q, reply);
    }
    if (version && reply.status == 200 && !reply.no_store) cache.Put(key, *version, reply.body);
  }

  // The whole body into `body`; the problem when it is too large or ends before it is complete
  // (a short body is never parsed, let alone stored).
  std::optional<Problem> ReadBody(const httplib::Request& req, const httplib::ContentReader& reader,
                                  std::string* body) {
    const std::size_t max = options.limits.max_body;
    const auto too_large = [&] {
      return MakeProblem(http_errors::kPayloadTooLarge,
                         "the body is larger than " + std::to_string(max) + " bytes");
    };
    if (req.has_header("Content-Length")) {
      const auto n = ParseNumber(req.get_header_value("Content-Length"));
      if (n && *n > static_cast<double>(max)) return too_large();
    }
    bool too_big = false;
    const bool complete = reader([&](const char* data, std::size_t n) {
      if (body->size() + n > max) {
        too_big = true;
        return false;
      }
      body->append(data, n);
      return true;
    });
    t_bytes_in = body->size();
    if (too_big) return too_large();
    if (!complete) {
      if (const HttpError* e = Transport::TransportRefusal(); e != nullptr && e->http == 408)
        return MakeProblem(*e, "the body did not arrive within the body deadline");
      return BadRequest("the body ended before it was complete");
    }
    return std::nullopt;
  }

  void Log(const httplib::Request& req, const httplib::Response& res) {
    Transport::AnswerWritten(res.get_header_value("Connection") == "close");
    const double secs = std::chrono::duration<double>(SteadyClock::now() - t_start).count();
    metrics.Request(t_route, req.method, res.status, secs);
    if (!options.log_requests) return;
    // bytes_in: the body as the handler read it (chunked framing removed); for a body refused
    // before it was read, what came off the wire (the lingering close drains it).
    WriteAccessLine({SystemNowMs(), req.method, t_route, res.status, secs,
                     t_bytes_in > 0 ? t_bytes_in : Transport::BodyBytes(), res.body.size(),
                     req.remote_addr});
  }
};

HttpServer::HttpServer(Service* service, HttpOptions options, Auth* auth)
    : impl_(std::make_unique<Impl>(service, std::move(options), auth)) {
  Impl& m = *impl_;
  m.metrics.warming = [&m] {
    std::lock_guard<std::mutex> l(m.warmer_mu);
    return m.warmer ? m.warmer->waiting() : 0;
  };
  m.metrics.connections = [&m] {
    const Transport::Counts c = m.http.counts();
    return Metrics::Connections{c.open, c.idle, c.shed, c.max_connections};
  };
  httplib::Server& s = m.http;
  s.set_keep_alive_max_count(100000);  // only what the Keep-Alive header says: Transport decides
  // The body limit is enforced per route by the dispatcher (imports are streamed, unbounded).
  s.set_payload_max_length(std::numeric_limits<std::size_t>::max() / 2);
  s.set_socket_options([&m](socket_t sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    m.listen_fd = sock;
  });
  s.set_pre_routing_handler([](const httplib::Request& req, httplib::Response& res) {
    Transport::HeadersRead();
    t_start = SteadyClock::now();
    t_route = "unmatched";
    t_bytes_in = 0;
    if (std::optional<Problem> p = FramingProblem(req)) {
      Reply reply;
      reply.close = true;  // the body's end is unknown: nothing after it can be read
      reply.Problem(*p);
      Send(reply, res);
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  // cpp-httplib's own refusals (a bad request line, headers cut by a deadline or a limit) come
  // with no body: they get their problem+json here, with the transport's status when it has one.
  s.set_error_handler(
      httplib::Server::HandlerWithResponse([](const httplib::Request&, httplib::Response& res) {
        if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
        const HttpError* e = Transport::TransportRefusal();
        Reply reply;
        reply.close = true;
        if (e != nullptr) {
          reply.Problem(MakeProblem(*e, e->http == 408 ? "the request did not arrive in time"
                                                       : "the request headers are too large"));
        } else {
          Problem p = MakeProblem(http_errors::kBadRequest, res.status == 414
                                                                ? "the request line is too long"
                                                                : "the request is not valid HTTP");
          if (res.status == 414) {
            p.http = 414;
            p.title = "URI Too Long";
          }
          reply.Problem(p);
        }
        Send(reply, res);
        return httplib::Server::HandlerResponse::Handled;
      }));
  s.set_exception_handler([](const httplib::Request&, httplib::Response& res,
                             std::exception_ptr ep) {
    std::string what = "unknown exception";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    std::fprintf(stderr, "a3pd: a handler threw: %s\n", what.c_str());
    Reply reply;
    reply.close = true;  // the request's body may still be on the wire
    reply.Problem(MakeProblem(http_errors::kInternal, "the daemon failed to answer; see its log"));
    Send(reply, res);
  });
  s.set_logger(
      [&m](const httplib::Request& req, const httplib::Response& res) { m.Log(req, res); });
  auto plain = [&m](const httplib::Request& req, httplib::Response& res) {
    m.Dispatch(req, res, nullptr);
  };
  auto with_body = [&m](const httplib::Request& req, httplib::Response& res,
                        const httplib::ContentReader& reader) { m.Dispatch(req, res, &reader); };
  s.Get(".*", plain);
  s.Delete(".*", plain);
  s.Post(".*", with_body);
  s.Put(".*", with_body);
  s.Patch(".*", with_body);
  s.Options(".*", plain);
}

HttpServer::~HttpServer() = default;

StatusOr<int> HttpServer::Bind() {
  Impl& m = *impl_;
  RETURN_IF_ERROR(m.http.Init());
  int port = m.options.port;
  errno = 0;
  const bool bound = port == 0 ? (port = m.http.bind_to_any_port(m.options.host)) > 0
                               : m.http.bind_to_port(m.options.host, port);
  if (!bound) {
    const int err = errno;
    const std::string where = m.options.host + ":" + std::to_string(m.options.port);
    std::string why = err != 0 ? std::strerror(err) : "the address cannot be used";
    if (err == EADDRINUSE) why += ": another a3pd, or another program, listens there";
    if (err == EACCES) why += ": ports below 1024 need privileges";
    if (err == EADDRNOTAVAIL) why += ": no interface of this machine has that address";
    return UnavailableError("cannot listen on " + where + " (" + why +
                            "); choose another with --listen HOST:PORT");
  }
  // cpp-httplib listens with a backlog of 5 (fixed in Debian's build); Linux takes a second
  // listen() on the same socket as a new backlog (capped by net.core.somaxconn).
  if (m.listen_fd >= 0) ::listen(m.listen_fd, 4096);
  return port;
}

Status HttpServer::Run() {
  {
    Impl& m = *impl_;
    std::lock_guard<std::mutex> l(m.warmer_mu);
    if (!m.stopping) {
      m.warmer = std::make_unique<AnswerWarmer>(
          m.service->changes(),
          [&m](const std::string& robot, const std::string& task,
               const std::function<bool()>& cancelled) { m.WarmTask(robot, task, cancelled); });
    }
  }
  const bool listened = impl_->http.listen_after_bind();
  {
    // However serving ended, the warmer ends with it: the service it reads may go next.
    std::lock_guard<std::mutex> l(impl_->warmer_mu);
    impl_->warmer.reset();
  }
  if (!listened) return UnavailableError("the listener stopped with an error");
  return OkStatus();
}

void HttpServer::Stop() {
  impl_->stopping = true;  // running queries give up (Canceller)
  impl_->http.stop();
  std::lock_guard<std::mutex> l(impl_->warmer_mu);
  impl_->warmer.reset();  // stops it
}

bool HttpServer::tls() const { return impl_->http.tls(); }

std::vector<HttpServer::RouteInfo> HttpServer::Routes() const {
  std::vector<RouteInfo> out;
  for (const Route& r : impl_->routes.routes()) {
    out.push_back({std::string(r.method), std::string(r.pattern), std::string(r.request_schema),
                   std::string(r.response_schema),
                   std::vector<std::string>(r.params.begin(), r.params.end())});
  }
  return out;
}

}  // namespace a3p::server
