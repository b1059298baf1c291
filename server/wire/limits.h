// The request limits of the API, in one place: the defaults here are the documented ones
// (docs/api.md), `a3pd --help` prints them, and the parsers read them from here.
#pragma once

#include <cstddef>

namespace a3p::server {

struct Limits {
  std::size_t max_body = 16 << 20;           // bytes of a JSON body; larger bodies get 413
  std::size_t max_batch = 10000;             // outcomes or steps per request
  int max_depth = 32;                        // JSON nesting
  std::size_t max_states = 1000;             // states of a task definition
  std::size_t max_approaches = 256;          // approaches of a state (definitions, ?approaches=)
  std::size_t max_import_line = 1 << 16;     // bytes of one import line
  std::size_t max_listed_rejections = 1000;  // rejected import rows listed in an answer
  std::size_t max_problem_errors = 100;      // field errors listed in one problem
  std::size_t metrics_tasks =
      20;                      // tasks with series of their own in /metrics (most outcomes first)
  int max_event_streams = 64;  // open GET /v1/events streams; more are answered 503
};

}  // namespace a3p::server
