// Problem: an error answer (RFC 9457 problem+json), made from a row of the one error table
// (include/a3p/errors.h) or from a Status. Field errors name the field by JSON pointer:
// /outcomes/3/duration in a body, /query/NAME, /path/NAME, /headers/NAME, /line/N[/field].
#pragma once

#include <string>
#include <vector>

#include "a3p/errors.h"
#include "a3p/status.h"

namespace a3p::server {

struct FieldError {
  std::string pointer;
  std::string message;
};

struct Problem {
  int http = 400;
  StatusCode code = StatusCode::kInvalidArgument;
  std::string title;
  std::string detail;
  std::vector<FieldError> errors;
};

Problem MakeProblem(const HttpError& kind, std::string detail, std::vector<FieldError> errors = {});
// 400 with the field errors; the detail names the first field when there is one.
Problem BadRequest(std::string detail, std::vector<FieldError> errors = {});
// 400 whose detail is made from the errors ("POINTER MESSAGE", or "N fields are invalid").
// REQUIRES: !errors.empty().
Problem InvalidFields(std::vector<FieldError> errors);
// The answer to a failed Status, by its code's row of the error table.
Problem ProblemFrom(const Status& s);
std::string EncodeProblem(const Problem& p);

}  // namespace a3p::server
