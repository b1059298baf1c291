// a3pd's command line (CLI11) over DaemonSettings (server/daemon/config.h): every flag, its
// environment variable (A3P_ and the flag's name in capitals, `-` as `_`: --max-body is
// A3P_MAX_BODY) and its config-file key, with precedence flag > environment > config file >
// default. Exits with the reason (status 2) when a setting is not valid, naming the variable when
// the environment gave it.
#pragma once

#include "server/daemon/config.h"

namespace a3p::server {

DaemonSettings ParseSettings(int argc, char** argv);

}  // namespace a3p::server
