#include "server/net/forward.h"

#include <httplib.h>
#include <strings.h>

#include <chrono>

namespace a3p::server {
namespace {

// RFC 3986's percent-encoding of a query component.
void AppendEncoded(const std::string& s, std::string* out) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' ||
        c == '.' || c == '_' || c == '~') {
      out->push_back(ch);
    } else {
      out->push_back('%');
      out->push_back(kHex[c >> 4]);
      out->push_back(kHex[c & 15]);
    }
  }
}

std::chrono::microseconds Seconds(double s) {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::duration<double>(s));
}

}  // namespace

const std::string* Answer::Header(const std::string& name) const {
  for (const auto& [k, v] : headers) {
    if (::strcasecmp(k.c_str(), name.c_str()) == 0) return &v;
  }
  return nullptr;
}

std::optional<Answer> Forward(const std::string& url, const Outgoing& out, double connect_s,
                              double answer_s, std::string* why) {
  httplib::Client client(url);
  client.set_connection_timeout(Seconds(connect_s));
  client.set_read_timeout(Seconds(answer_s));
  client.set_write_timeout(Seconds(answer_s));
  client.set_keep_alive(false);
  httplib::Request req;
  req.method = out.method;
  req.path = out.path;
  if (out.query != nullptr) {
    char sep = '?';
    for (const auto& [k, v] : *out.query) {
      req.path.push_back(sep);
      sep = '&';
      AppendEncoded(k, &req.path);
      req.path.push_back('=');
      AppendEncoded(v, &req.path);
    }
  }
  for (const auto& [k, v] : out.headers) req.set_header(k, v);
  if (out.body != nullptr) req.body = *out.body;
  const httplib::Result res = client.send(req);
  if (!res) {
    *why = httplib::to_string(res.error());
    return std::nullopt;
  }
  Answer a;
  a.status = res->status;
  a.body = res->body;
  for (const auto& [k, v] : res->headers) a.headers.emplace_back(k, v);
  return a;
}

}  // namespace a3p::server
