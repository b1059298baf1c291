// The access log: one JSON line per answered request on stderr (docs/ops.md, "Logs"), written
// whole with one fwrite so that lines of concurrent requests never interleave.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace a3p::server {

struct AccessLine {
  std::int64_t at_ms = 0;
  std::string_view method;
  std::string_view route;  // the route's pattern, or what refused it ("not_found", ...)
  int status = 0;
  double seconds = 0.0;
  std::size_t bytes_in = 0, bytes_out = 0;
  std::string_view remote;
};

void WriteAccessLine(const AccessLine& l);

}  // namespace a3p::server
