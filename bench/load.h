// The load of bench/http_bench: daemons started as child processes (the port read off their
// "listening on" line), keep-alive client threads sending a request in a loop for a while, and
// the figures of such a run printed beside a baseline's.
#pragma once

#include <httplib.h>
#include <sys/types.h>

#include <functional>
#include <string>
#include <vector>

namespace a3p::bench {

struct Proc {
  pid_t pid = -1;
  int port = 0;
};

// Starts `args` (stderr to /dev/null) and waits for its first stdout line, which names its port.
Proc Spawn(std::vector<std::string> args);
// SIGTERM, then reap.
void Stop(Proc& p);
// The process's peak resident set (VmHWM) in KiB; -1 when unknown.
long PeakRssKb(pid_t pid);

struct Load {
  double seconds = 0;
  long requests = 0;
  long errors = 0;
  double p50_ms = 0, p99_ms = 0;
  double rate() const { return requests / seconds; }
};

// `conns` keep-alive connections for `seconds`, each sending request(i) in a loop (i unique
// across connections); `token`, when not empty, as their bearer token.
Load Run(int port, int conns, double seconds,
         const std::function<httplib::Result(httplib::Client&, long)>& request,
         const std::string& token = "");

// One line of figures; with `base`, the rate and p99 beside the baseline's.
void Row(const char* name, const Load& l, const Load* base, const char* unit = "req/s",
         double per_request = 1.0);

}  // namespace a3p::bench
