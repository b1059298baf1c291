// The a3p CLI's commands for operators: `a3p health` (the container's health probe) and
// `a3p backup --out FILE`; and where the daemon is when --server is not given.
#pragma once

#include <string>

#include "a3p/client.h"
#include "clients/tools/cli_output.h"

namespace a3p::tools {

// The daemon every command asks: --server (or A3P_SERVER) when given; else the URL a3pd wrote
// to its --address-file (A3P_ADDRESS_FILE, set in the container image), so the health probe and
// `docker exec a3pd a3p ...` follow the configured address whatever set it; else
// http://$A3P_LISTEN (0.0.0.0 and :: asked on loopback); else `fallback` (127.0.0.1:7433).
std::string DaemonUrl(bool server_given, const std::string& fallback);

// GET /readyz once, within `timeout` seconds, without retries: exit 0 ready, 3 no answer, 5 not
// ready. https on loopback is not verified (a probe checks liveness, not identity).
int Health(client::ClientOptions options, double timeout, Output& out);

// Writes a consistent copy of the daemon's database to `file` (which must not exist).
int Backup(client::Client& c, Output& out, const std::string& file);

}  // namespace a3p::tools
