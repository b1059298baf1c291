// The flags every client program (the a3p CLI, a3p-corridor) shares: where the daemon is and how
// to reach it. Each is also read from its environment variable.
//
//   --server URL   A3P_SERVER    the daemon; not given: the URL a3pd wrote to its --address-file
//                                (A3P_ADDRESS_FILE, set in the container image), else
//                                http://$A3P_LISTEN (0.0.0.0 and :: asked on loopback), else
//                                http://127.0.0.1:7433
//   --token T      A3P_TOKEN     bearer token (docs/ops.md, "Securing a3pd")
//   --ca-file F    A3P_CA_FILE   https: PEM CA bundle to verify the daemon with
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "a3p/client.h"

namespace a3p::tools {

struct ClientFlags {
  std::string server = "http://127.0.0.1:7433";
  client::ClientOptions options;
  CLI::Option* server_flag = nullptr;

  // The options with the daemon's URL resolved as above. REQUIRES: the command line was parsed.
  client::ClientOptions Resolved() const;
};

// Adds --server, --token and --ca-file to `app`.
void AddClientFlags(CLI::App& app, ClientFlags* flags);

// The daemon's URL when --server was not given (see above); `fallback` when nothing says.
std::string DaemonUrl(bool server_given, const std::string& fallback);

}  // namespace a3p::tools
