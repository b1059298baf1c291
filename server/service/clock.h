// The daemon's wall clock, injectable: tests of anything stamped with a time (received_ms,
// history points, created_at) set it instead of sleeping.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>

namespace a3p::server {

// Milliseconds since the Unix epoch.
using Clock = std::function<std::int64_t()>;

inline std::int64_t SystemNowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace a3p::server
