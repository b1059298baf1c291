// The one error table: how a Status code travels over HTTP (status, title) and back. The server
// answers by it (server/wire/problem.h), the client library reads answers by it, and docs/api.md's
// status table is this table.
//
// A code has one primary HTTP status; a few refusals of the transport are more specific than
// their code's primary status (405, 408, 413, 415, 429, 431) and are rows of their own, chosen
// by name.
#pragma once

#include <string_view>

#include "a3p/status.h"

namespace a3p {

struct HttpError {
  int http;
  std::string_view title;
  StatusCode code;  // the `code` member of the problem+json
};

namespace http_errors {
inline constexpr HttpError kBadRequest{400, "Bad Request", StatusCode::kInvalidArgument};
inline constexpr HttpError kOutOfRange{400, "Bad Request", StatusCode::kOutOfRange};
inline constexpr HttpError kUnauthorized{401, "Unauthorized", StatusCode::kUnauthenticated};
inline constexpr HttpError kForbidden{403, "Forbidden", StatusCode::kPermissionDenied};
inline constexpr HttpError kNotFound{404, "Not Found", StatusCode::kNotFound};
inline constexpr HttpError kMethodNotAllowed{405, "Method Not Allowed", StatusCode::kUnimplemented};
inline constexpr HttpError kConflict{409, "Conflict", StatusCode::kFailedPrecondition};
inline constexpr HttpError kAlreadyExists{409, "Conflict", StatusCode::kAlreadyExists};
inline constexpr HttpError kPayloadTooLarge{413, "Payload Too Large",
                                            StatusCode::kResourceExhausted};
inline constexpr HttpError kUnsupportedMediaType{415, "Unsupported Media Type",
                                                 StatusCode::kInvalidArgument};
inline constexpr HttpError kInternal{500, "Internal Server Error", StatusCode::kInternal};
inline constexpr HttpError kDataLoss{500, "Internal Server Error", StatusCode::kDataLoss};
inline constexpr HttpError kNotImplemented{501, "Not Implemented", StatusCode::kUnimplemented};
inline constexpr HttpError kUnavailable{503, "Service Unavailable", StatusCode::kUnavailable};
// The store refused a write for lack of room (SQLITE_FULL): nothing was stored, retry later.
// The transport's refusals (server/net/transport.h): a request too slow to arrive, a client over
// its connection cap, headers over their limits.
inline constexpr HttpError kRequestTimeout{408, "Request Timeout", StatusCode::kDeadlineExceeded};
inline constexpr HttpError kTooManyRequests{429, "Too Many Requests",
                                            StatusCode::kResourceExhausted};
inline constexpr HttpError kHeadersTooLarge{431, "Request Header Fields Too Large",
                                            StatusCode::kInvalidArgument};
inline constexpr HttpError kStoreFull{503, "Service Unavailable", StatusCode::kResourceExhausted};
inline constexpr HttpError kTimeout{504, "Gateway Timeout", StatusCode::kDeadlineExceeded};
}  // namespace http_errors

// Each code's primary row, in the order a client reading a bare HTTP status should prefer
// (a 409 without a code is read as failed_precondition, a 503 as unavailable).
inline constexpr HttpError kPrimaryHttpErrors[] = {
    http_errors::kBadRequest,     http_errors::kOutOfRange,  http_errors::kUnauthorized,
    http_errors::kForbidden,      http_errors::kNotFound,    http_errors::kConflict,
    http_errors::kAlreadyExists,  http_errors::kInternal,    http_errors::kDataLoss,
    http_errors::kNotImplemented, http_errors::kUnavailable, http_errors::kStoreFull,
    http_errors::kTimeout,
};

// The row a Status of this code is answered with. REQUIRES: code != kOk.
constexpr const HttpError& HttpErrorOf(StatusCode code) {
  for (const HttpError& e : kPrimaryHttpErrors) {
    if (e.code == code) return e;
  }
  return http_errors::kInternal;
}

// The code of an error answer: its `code` member when it names one, else read from the status
// (an answer from a proxy or an older daemon has no code).
constexpr StatusCode StatusCodeOfAnswer(std::string_view code_name, int http) {
  if (auto c = StatusCodeFromName(code_name); c && *c != StatusCode::kOk) return *c;
  for (const HttpError& e : {http_errors::kPayloadTooLarge, http_errors::kMethodNotAllowed,
                             http_errors::kUnsupportedMediaType, http_errors::kRequestTimeout,
                             http_errors::kTooManyRequests, http_errors::kHeadersTooLarge}) {
    if (e.http == http) return e.code;
  }
  for (const HttpError& e : kPrimaryHttpErrors) {
    if (e.http == http) return e.code;
  }
  return http >= 400 && http < 500 ? StatusCode::kInvalidArgument : StatusCode::kInternal;
}

}  // namespace a3p
