#include "clients/tools/cli_ops.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>

namespace a3p::tools {

std::string DaemonUrl(bool server_given, const std::string& fallback) {
  if (server_given) return fallback;
  if (const char* file = std::getenv("A3P_ADDRESS_FILE"); file != nullptr && *file != '\0') {
    std::ifstream in(file);
    std::string url;
    if (std::getline(in, url) && !url.empty()) return url;
  }
  if (const char* listen = std::getenv("A3P_LISTEN"); listen != nullptr && *listen != '\0') {
    std::string l = listen;
    const std::size_t colon = l.rfind(':');
    if (colon != std::string::npos) {
      std::string host = l.substr(0, colon);
      if (host == "0.0.0.0") host = "127.0.0.1";
      if (host == "[::]" || host == "::") host = "[::1]";
      return "http://" + host + l.substr(colon);
    }
  }
  return fallback;
}

int Health(client::ClientOptions options, double timeout, Output& out) {
  options.retries = 0;
  options.timeout_seconds = timeout;
  options.loopback_unverified = true;
  const std::string url = options.server;
  client::Client c(std::move(options));
  const Status s = c.Health();
  if (!s.ok()) return out.Fail(s);
  return out.Answer("{\"status\":\"ready\",\"url\":\"" + url + "\"}",
                    [&] { std::printf("ready: %s\n", url.c_str()); });
}

int Backup(client::Client& c, Output& out, const std::string& file) {
  if (::access(file.c_str(), F_OK) == 0) {
    return out.FileError(file, "it exists (a backup never overwrites a file)");
  }
  const bool tty = isatty(STDERR_FILENO) != 0;
  StatusOr<client::BackupAnswer> b = c.Backup(file, [tty](std::uint64_t got) {
    if (tty) std::fprintf(stderr, "\r  %.1f MB", static_cast<double>(got) / 1e6);
  });
  if (tty) std::fputc('\n', stderr);
  if (!b.ok()) return out.Fail(b.status());
  const std::string json = "{\"file\":\"" + file + "\",\"bytes\":" + std::to_string(b->bytes) +
                           ",\"outcomes\":" + std::to_string(b->outcomes) +
                           ",\"last_log_id\":" + std::to_string(b->last_log_id) + "}";
  return out.Answer(json, [&] {
    std::printf("backed up %lld outcomes (log ids up to %lld) to %s, %lld bytes\n",
                static_cast<long long>(b->outcomes), static_cast<long long>(b->last_log_id),
                file.c_str(), static_cast<long long>(b->bytes));
  });
}

}  // namespace a3p::tools
