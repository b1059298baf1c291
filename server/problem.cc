#include "server/problem.h"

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

}  // namespace a3p::server
