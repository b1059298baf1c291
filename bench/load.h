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
// Its resident set now, in KiB (-1 when unknown).
long RssKb(pid_t pid);

struct Load {
  double seconds = 0;
  long requests = 0;
  long errors = 0;
  double p50_ms = 0, p99_ms = 0;
  double rate_lo = 0, rate_hi = 0;  // the rounds' lowest and highest rates (Merge)
  // CPU time used meanwhile by the server and by this process (the client), when measured: on a
  // machine the two share, what bounds the rate (Row prints them per request).
  double server_cpu_s = 0, client_cpu_s = 0;
  double rate() const { return requests / seconds; }
};

// The CPU time (user and system) `pid` has used so far, in seconds; 0 when unknown. In clock
// ticks (10 ms): measure runs of a second or more.
double CpuSeconds(pid_t pid);
// `run()`'s load, with the CPU time `server` and this process used during it.
Load WithCpu(pid_t server, const std::function<Load()>& run);

// Rounds of one figure as one: requests and time summed, the worst p99, the mean p50, the
// rounds' rate range.
Load Merge(const std::vector<Load>& rounds);

// `conns` keep-alive connections for `seconds`, each sending request(i) in a loop (i unique
// across connections); `token`, when not empty, as their bearer token.
Load Run(int port, int conns, double seconds,
         const std::function<httplib::Result(httplib::Client&, long)>& request,
         const std::string& token = "");

// Open loop (wrk2's): requests are due at `rate` per second in all, spread over `conns`
// keep-alive connections; a latency counts from when its request was due, so a server that
// falls behind is not flattered by a client that waits for it.
Load RunOpen(int port, int conns, double rate, double seconds,
             const std::function<httplib::Result(httplib::Client&, long)>& request);

// Connections that connect and never send a byte, from many loopback addresses (each address
// under a3pd's per-address cap), held until destroyed.
class IdleConnections {
 public:
  IdleConnections(int port, int count, int per_address);
  ~IdleConnections();
  IdleConnections(const IdleConnections&) = delete;
  IdleConnections& operator=(const IdleConnections&) = delete;
  int open() const { return static_cast<int>(fds_.size()); }

 private:
  std::vector<int> fds_;
};

// nginx (Debian's nginx-light, `return 200` with a small JSON body) on a free port, in `dir`;
// pid -1 when nginx is not installed.
Proc SpawnNginx(const std::string& dir);

// One line of figures; with `base`, the rate and p99 beside the baseline's; with `nginx`, beside
// nginx's too.
void Row(const char* name, const Load& l, const Load* base, const char* unit = "req/s",
         double per_request = 1.0, const Load* nginx = nullptr);

}  // namespace a3p::bench
