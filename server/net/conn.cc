#include "server/net/conn.h"

#include <algorithm>

namespace a3p::server {

bool HeadReady(const std::string& in, std::size_t from, std::size_t max_bytes,
               std::size_t max_lines) {
  if (in.size() > max_bytes) return true;
  // The end may straddle `from`: look from 3 bytes before it ("\r\n\r\n", or "\n\n").
  const std::size_t at = from >= 3 ? from - 3 : 0;
  if (in.find("\n\r\n", at) != std::string::npos || in.find("\n\n", at) != std::string::npos)
    return true;
  return static_cast<std::size_t>(std::count(in.begin(), in.end(), '\n')) > max_lines + 1;
}

}  // namespace a3p::server
