#include "clients/tools/cli_output.h"

#include <cstdio>
#include <nlohmann/json.hpp>

#include "a3p/errors.h"

namespace a3p::tools {
namespace {

using Json = nlohmann::json;

int ExitOf(const Status& s, int http) {
  if (http >= 500) return kDaemonError;
  if (http >= 400) return kRefused;
  switch (s.code()) {
    case StatusCode::kUnavailable:
      return kUnreachable;
    case StatusCode::kInternal:
    case StatusCode::kDataLoss:
      return kDaemonError;
    default:
      return kRefused;
  }
}

// Every field error of a problem, one per line (the Status message has the first only).
void PrintFieldErrors(const Json& p) {
  if (!p.is_object() || !p.contains("errors") || !p["errors"].is_array()) return;
  for (const Json& e : p["errors"]) {
    std::fprintf(stderr, "  %s: %s\n", e.value("pointer", "").c_str(),
                 e.value("message", "").c_str());
  }
}

}  // namespace

void Output::Problem(int status, const std::string& body) {
  problem_status_ = status;
  problem_body_ = body;
}

int Output::Fail(const Status& s) {
  const Json p = Json::parse(problem_body_, nullptr, false);
  const int code = ExitOf(s, problem_body_.empty() ? 0 : problem_status_);
  if (json_) {
    if (p.is_object()) {
      std::printf("%s\n", p.dump().c_str());
    } else {
      // No answer to show: a problem of our own, in the daemon's format.
      std::printf("%s\n",
                  Json{{"type", code == kUnreachable ? "urn:a3p:problem:client:unreachable"
                                                     : "urn:a3p:problem:client:error"},
                       {"title", code == kUnreachable ? "Daemon unreachable"
                                                      : std::string(HttpErrorOf(s.code()).title)},
                       {"detail", s.message()},
                       {"code", std::string(StatusCodeName(s.code()))}}
                      .dump()
                      .c_str());
    }
    return code;
  }
  std::fprintf(stderr, "a3p: %s\n", s.ToString().c_str());
  const std::size_t errors = p.is_object() && p.contains("errors") ? p["errors"].size() : 0;
  if (errors > 1) PrintFieldErrors(p);
  return code;
}

int Output::FileError(const std::string& path, const std::string& why, bool write) {
  const std::string detail = (write ? "will not write " : "cannot read ") + path + ": " + why;
  if (json_) {
    std::printf("%s\n", Json{{"type", "urn:a3p:problem:client:file"},
                             {"title", write ? "Cannot write the file" : "Cannot read the file"},
                             {"detail", detail},
                             {"code", write ? "already_exists" : "not_found"}}
                            .dump()
                            .c_str());
  } else {
    std::fprintf(stderr, "a3p: %s\n", detail.c_str());
  }
  return kLocalFile;
}

}  // namespace a3p::tools
