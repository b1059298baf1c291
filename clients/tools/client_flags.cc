#include "clients/tools/client_flags.h"

#include <cstdlib>
#include <fstream>

namespace a3p::tools {

void AddClientFlags(CLI::App& app, ClientFlags* flags) {
  flags->server_flag =
      app.add_option("--server", flags->server,
                     "the daemon (not given: the URL in $A3P_ADDRESS_FILE, else $A3P_LISTEN)")
          ->envname("A3P_SERVER")
          ->capture_default_str();
  app.add_option("--token", flags->options.token, "bearer token (docs/ops.md, \"Securing a3pd\")")
      ->envname("A3P_TOKEN");
  app.add_option("--ca-file", flags->options.ca_file,
                 "https: PEM CA bundle to verify the daemon with")
      ->envname("A3P_CA_FILE");
}

client::ClientOptions ClientFlags::Resolved() const {
  client::ClientOptions o = options;
  o.server = DaemonUrl(server_flag != nullptr && server_flag->count() > 0, server);
  return o;
}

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

}  // namespace a3p::tools
