#include "server/wire/problem.h"

#include <nlohmann/json.hpp>

namespace a3p::server {

Problem MakeProblem(const HttpError& kind, std::string detail, std::vector<FieldError> errors) {
  return {kind.http, kind.code, std::string(kind.title), std::move(detail), std::move(errors)};
}

Problem BadRequest(std::string detail, std::vector<FieldError> errors) {
  return MakeProblem(http_errors::kBadRequest, std::move(detail), std::move(errors));
}

Problem InvalidFields(std::vector<FieldError> errors) {
  std::string detail = errors.size() == 1 ? errors[0].pointer + " " + errors[0].message
                                          : std::to_string(errors.size()) + " fields are invalid";
  return BadRequest(std::move(detail), std::move(errors));
}

Problem ProblemFrom(const Status& s) { return MakeProblem(HttpErrorOf(s.code()), s.message()); }

std::string EncodeProblem(const Problem& p) {
  nlohmann::ordered_json j;
  j["type"] = "urn:a3p:problem:" + std::string(StatusCodeName(p.code));
  j["title"] = p.title;
  j["status"] = p.http;
  j["detail"] = p.detail;
  j["code"] = StatusCodeName(p.code);
  if (!p.errors.empty()) {
    nlohmann::ordered_json e = nlohmann::ordered_json::array();
    for (const FieldError& f : p.errors)
      e.push_back({{"pointer", f.pointer}, {"message", f.message}});
    j["errors"] = std::move(e);
  }
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace a3p::server
