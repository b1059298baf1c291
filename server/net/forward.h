// A request sent on to another a3pd node of a cluster (docs/ops.md, "Running a cluster"), and its
// answer: plain values, so that the API's side (server/http/http_server.cc) decides what is sent
// and what of the answer a client sees. One connection per request, closed after it.
//
// Thread safety: Forward may run on any number of threads at once.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace a3p::server {

struct Outgoing {
  std::string method;
  std::string path;                                                // without the query
  const std::multimap<std::string, std::string>* query = nullptr;  // decoded; re-encoded here
  std::vector<std::pair<std::string, std::string>> headers;
  const std::string* body = nullptr;
};

struct Answer {
  int status = 0;
  std::vector<std::pair<std::string, std::string>> headers;  // as received
  std::string body;
  const std::string* Header(const std::string& name) const;  // case-insensitive; null: none
};

// Sends `out` to `url` (http://HOST:PORT); the answer, or the reason there was none (in *why).
// `connect_s`: a node that does not accept within it is taken for dead; `answer_s`: how long
// the answer may take.
std::optional<Answer> Forward(const std::string& url, const Outgoing& out, double connect_s,
                              double answer_s, std::string* why);

}  // namespace a3p::server
