#include "server/http/forward.h"

#include <array>
#include <chrono>

#include "a3p/errors.h"
#include "server/wire/problem.h"

namespace a3p::server {
namespace {

// RFC 3986's percent-encoding of a query component.
void AppendEncoded(std::string_view s, std::string* out) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  for (const unsigned char c : s) {
    if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' ||
        c == '.' || c == '_' || c == '~') {
      out->push_back(static_cast<char>(c));
    } else {
      out->push_back('%');
      out->push_back(kHex[c >> 4]);
      out->push_back(kHex[c & 15]);
    }
  }
}

std::string Target(const httplib::Request& req) {
  std::string t = req.path;
  char sep = '?';
  for (const auto& [k, v] : req.params) {
    t.push_back(sep);
    sep = '&';
    AppendEncoded(k, &t);
    t.push_back('=');
    AppendEncoded(v, &t);
  }
  return t;
}

// The request headers the owner needs: who asks and what the body is. (Validators stay here:
// this node computes its ETag from the owner's body, as it does for its own answers.)
constexpr std::array kAsked = {"Authorization", "Content-Type", "Accept"};
// The answer headers a client reads; framing, compression and CORS are this node's own.
constexpr std::array kAnswered = {"Retry-After", "Location", "WWW-Authenticate", "Allow",
                                  "Cache-Control"};

}  // namespace

bool Forward(const std::string& url, const httplib::Request& req, const std::string& body,
             const ForwardOptions& options, Reply& reply) {
  httplib::Client client(url);
  const auto seconds = [](double s) {
    return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::duration<double>(s));
  };
  client.set_connection_timeout(seconds(options.connect_s));
  client.set_read_timeout(seconds(options.answer_s));
  client.set_write_timeout(seconds(options.answer_s));
  client.set_keep_alive(false);
  httplib::Request out;
  out.method = req.method;
  out.path = Target(req);
  for (const char* h : kAsked) {
    if (req.has_header(h)) out.set_header(h, req.get_header_value(h));
  }
  out.set_header(std::string(kForwardedBy), options.node);
  out.body = body;
  const httplib::Result res = client.send(out);
  if (!res) {
    reply.Problem(MakeProblem(http_errors::kUnavailable,
                              "the node that holds this task (" + url + ") did not answer (" +
                                  httplib::to_string(res.error()) + "); ask again"));
    return false;
  }
  reply.status = res->status;
  reply.body = res->body;
  reply.type = res->get_header_value("Content-Type");
  for (const char* h : kAnswered) {
    if (res->has_header(h)) reply.headers.emplace_back(h, res->get_header_value(h));
  }
  return !res->has_header(std::string(kNotHere).c_str());
}

}  // namespace a3p::server
