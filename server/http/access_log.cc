#include "server/http/access_log.h"

#include <algorithm>
#include <cstdio>
#include <string>

#include "server/wire/wire.h"

namespace a3p::server {

void WriteAccessLine(const AccessLine& l) {
  char line[768];
  const std::string ts = wire::Rfc3339(l.at_ms);
  const int n =
      std::snprintf(line, sizeof line,
                    "{\"ts\":\"%s\",\"method\":\"%.*s\",\"route\":\"%.*s\",\"status\":%d,"
                    "\"ms\":%.3f,\"bytes_in\":%zu,\"bytes_out\":%zu,\"remote\":\"%.*s\"}\n",
                    ts.c_str(), static_cast<int>(l.method.size()), l.method.data(),
                    static_cast<int>(l.route.size()), l.route.data(), l.status, l.seconds * 1e3,
                    l.bytes_in, l.bytes_out, static_cast<int>(l.remote.size()), l.remote.data());
  if (n > 0)
    std::fwrite(line, 1, static_cast<std::size_t>(std::min<int>(n, sizeof line - 1)), stderr);
}

}  // namespace a3p::server
