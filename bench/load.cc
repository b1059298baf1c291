#include "bench/load.h"

#include "bench/child_process.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <thread>

namespace a3p::bench {

using Clock = std::chrono::steady_clock;

Proc Spawn(std::vector<std::string> args) {
  const proc::Child child = proc::Start(args);
  if (child.pid <= 0 || child.port <= 0) {
    std::fprintf(stderr, "http_bench: %s did not start: %s\n", args[0].c_str(),
                 child.first_line.c_str());
    std::exit(1);
  }
  return {child.pid, child.port};
}

void Stop(Proc& p) {
  proc::Stop(p.pid, SIGTERM);
  p.pid = -1;
}

long PeakRssKb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

Load Run(int port, int conns, double seconds,
         const std::function<httplib::Result(httplib::Client&, long)>& request,
         const std::string& token) {
  std::atomic<bool> stop{false};
  std::vector<std::vector<float>> lat(static_cast<std::size_t>(conns));
  std::vector<long> errs(static_cast<std::size_t>(conns), 0);
  std::vector<std::thread> ts;
  const auto t0 = Clock::now();
  for (int c = 0; c < conns; ++c) {
    ts.emplace_back([&, c] {
      httplib::Client cli("127.0.0.1", port);
      cli.set_keep_alive(true);
      cli.set_tcp_nodelay(true);
      cli.set_read_timeout(30, 0);
      if (!token.empty()) cli.set_bearer_token_auth(token.c_str());
      long i = static_cast<long>(c) << 32;
      auto& l = lat[static_cast<std::size_t>(c)];
      l.reserve(1 << 20);
      while (!stop.load(std::memory_order_relaxed)) {
        const auto a = Clock::now();
        auto r = request(cli, i++);
        const auto b = Clock::now();
        if (!r || r->status != 200) {
          ++errs[static_cast<std::size_t>(c)];
          continue;
        }
        l.push_back(std::chrono::duration<float, std::milli>(b - a).count());
      }
    });
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  stop = true;
  for (auto& t : ts) t.join();
  Load out;
  out.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  std::vector<float> all;
  for (auto& l : lat) all.insert(all.end(), l.begin(), l.end());
  for (long e : errs) out.errors += e;
  out.requests = static_cast<long>(all.size());
  if (!all.empty()) {
    std::sort(all.begin(), all.end());
    out.p50_ms = all[all.size() / 2];
    out.p99_ms = all[std::min(all.size() - 1, all.size() * 99 / 100)];
  }
  return out;
}

void Row(const char* name, const Load& l, const Load* base, const char* unit, double per_request) {
  std::printf("  %-34s %10.0f %-10s p50 %6.2f ms  p99 %6.2f ms  errors %ld", name,
              l.rate() * per_request, unit, l.p50_ms, l.p99_ms, l.errors);
  if (base != nullptr) {
    std::printf("   | rate %.0f%% of minimal, p99 %.2fx", 100.0 * l.rate() / base->rate(),
                base->p99_ms > 0 ? l.p99_ms / base->p99_ms : 0.0);
  }
  std::printf("\n");
  std::fflush(stdout);
}

}  // namespace a3p::bench
