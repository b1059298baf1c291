#include "bench/load.h"

#include "bench/child_process.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <latch>
#include <sstream>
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

namespace {

long StatusKb(pid_t pid, const char* field) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  const std::size_t n = std::strlen(field);
  while (std::getline(in, line)) {
    if (line.compare(0, n, field) == 0) return std::stol(line.substr(n));
  }
  return -1;
}

}  // namespace

double CpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Fields after the command's closing parenthesis (the command may hold spaces): state is the
  // 3rd field, utime and stime the 14th and 15th.
  const auto close = stat.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream rest(stat.substr(close + 2));
  std::string field;
  double ticks = 0;
  for (int f = 3; f <= 15 && rest >> field; ++f) {
    if (f >= 14) ticks += std::stod(field);
  }
  return ticks / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

Load WithCpu(pid_t server, const std::function<Load()>& run) {
  const double s0 = CpuSeconds(server), c0 = CpuSeconds(::getpid());
  Load l = run();
  l.server_cpu_s = CpuSeconds(server) - s0;
  l.client_cpu_s = CpuSeconds(::getpid()) - c0;
  return l;
}

long PeakRssKb(pid_t pid) { return StatusKb(pid, "VmHWM:"); }
long RssKb(pid_t pid) { return StatusKb(pid, "VmRSS:"); }

namespace {

// One run's figures from its connections' latencies (ms) and error counts, since `t0`.
Load Summary(Clock::time_point t0, const std::vector<std::vector<float>>& lat,
             const std::vector<long>& errs) {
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
  out.rate_lo = out.rate_hi = out.rate();
  return out;
}

// A connection's first request, before the clock starts: connecting is not what is measured (a
// server whose listen backlog is short drops a burst of SYNs, and each costs a second's
// retransmit), and the connections start together.
void Connect(httplib::Client& cli,
             const std::function<httplib::Result(httplib::Client&, long)>& request, long i,
             std::latch& connected, std::latch& go) {
  (void)request(cli, i);
  connected.count_down();
  go.wait();
}

}  // namespace

Load Run(int port, int conns, double seconds,
         const std::function<httplib::Result(httplib::Client&, long)>& request,
         const std::string& token) {
  std::atomic<bool> stop{false};
  std::vector<std::vector<float>> lat(static_cast<std::size_t>(conns));
  std::vector<long> errs(static_cast<std::size_t>(conns), 0);
  std::vector<std::thread> ts;
  std::latch connected(conns), go(1);
  for (int c = 0; c < conns; ++c) {
    ts.emplace_back([&, c] {
      httplib::Client cli("127.0.0.1", port);
      cli.set_keep_alive(true);
      cli.set_tcp_nodelay(true);
      cli.set_read_timeout(30, 0);
      if (!token.empty()) cli.set_bearer_token_auth(token.c_str());
      long i = static_cast<long>(c) << 32;
      Connect(cli, request, i++, connected, go);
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
  connected.wait();
  const auto t0 = Clock::now();
  go.count_down();
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  stop = true;
  for (auto& t : ts) t.join();
  return Summary(t0, lat, errs);
}

Load Merge(const std::vector<Load>& rounds) {
  Load out;
  out.rate_lo = 1e300;
  for (const Load& l : rounds) {
    out.seconds += l.seconds;
    out.requests += l.requests;
    out.errors += l.errors;
    out.server_cpu_s += l.server_cpu_s;
    out.client_cpu_s += l.client_cpu_s;
    out.p50_ms += l.p50_ms / static_cast<double>(rounds.size());
    out.p99_ms = std::max(out.p99_ms, l.p99_ms);
    out.rate_lo = std::min(out.rate_lo, l.rate());
    out.rate_hi = std::max(out.rate_hi, l.rate());
  }
  return out;
}

Load RunOpen(int port, int conns, double rate, double seconds,
             const std::function<httplib::Result(httplib::Client&, long)>& request) {
  std::vector<std::vector<float>> lat(static_cast<std::size_t>(conns));
  std::vector<long> errs(static_cast<std::size_t>(conns), 0);
  std::vector<std::thread> ts;
  std::latch connected(conns), go(1);
  Clock::time_point t0, end;  // set before `go`
  const auto gap = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(conns / rate));  // between one connection's requests
  for (int c = 0; c < conns; ++c) {
    ts.emplace_back([&, c] {
      httplib::Client cli("127.0.0.1", port);
      cli.set_keep_alive(true);
      cli.set_tcp_nodelay(true);
      cli.set_read_timeout(30, 0);
      long i = static_cast<long>(c) << 32;
      Connect(cli, request, i++, connected, go);
      auto& l = lat[static_cast<std::size_t>(c)];
      // Each connection starts at its own offset, so the arrivals are evenly spread.
      auto due = t0 + gap * c / conns;
      for (; due < end; due += gap) {
        std::this_thread::sleep_until(due);
        auto r = request(cli, i++);
        const auto b = Clock::now();
        if (!r || r->status != 200) {
          ++errs[static_cast<std::size_t>(c)];
          continue;
        }
        l.push_back(std::chrono::duration<float, std::milli>(b - due).count());
      }
    });
  }
  connected.wait();
  t0 = Clock::now();
  end = t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  go.count_down();
  for (auto& t : ts) t.join();
  return Summary(t0, lat, errs);
}

IdleConnections::IdleConnections(int port, int count, int per_address) {
  rlimit lim{};
  if (::getrlimit(RLIMIT_NOFILE, &lim) == 0 && lim.rlim_cur < lim.rlim_max) {
    lim.rlim_cur = lim.rlim_max;  // the bench holds its side of every connection
    ::setrlimit(RLIMIT_NOFILE, &lim);
  }
  for (int i = 0; i < count; ++i) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) break;
    sockaddr_in from{};
    from.sin_family = AF_INET;
    const int a = 1 + i / per_address;  // 127.0.1.1, 127.0.1.2, ... then 127.0.2.x
    from.sin_addr.s_addr = htonl((127u << 24) | (static_cast<unsigned>(1 + a / 250) << 8) |
                                 static_cast<unsigned>(1 + a % 250));
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(static_cast<std::uint16_t>(port));
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::bind(fd, reinterpret_cast<sockaddr*>(&from), sizeof from) != 0 ||
        ::connect(fd, reinterpret_cast<sockaddr*>(&to), sizeof to) != 0) {
      ::close(fd);
      break;
    }
    fds_.push_back(fd);
  }
}

IdleConnections::~IdleConnections() {
  for (int fd : fds_) ::close(fd);
}

Proc SpawnNginx(const std::string& dir) {
  const char* nginx = "/usr/sbin/nginx";
  if (!std::filesystem::exists(nginx)) return {};
  // A free port: bound, read, let go (nginx takes it a moment later).
  const int probe = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t n = sizeof a;
  ::bind(probe, reinterpret_cast<sockaddr*>(&a), sizeof a);
  ::getsockname(probe, reinterpret_cast<sockaddr*>(&a), &n);
  const int port = ntohs(a.sin_port);
  ::close(probe);
  const std::string conf = dir + "/nginx.conf";
  std::ofstream(conf) << "daemon off; worker_processes 2; pid " << dir << "/nginx.pid;\n"
                      << "error_log " << dir << "/nginx.err;\n"
                      << "events { worker_connections 16384; }\n"
                      << "http { access_log off; keepalive_requests 100000000;\n"
                      << "  client_body_temp_path " << dir << "/nginx_body;\n"
                      << "  proxy_temp_path " << dir << "/nginx_proxy;\n"
                      << "  server { listen 127.0.0.1:" << port << " backlog=4096;\n"
                      << "    location / { default_type application/json;\n"
                      << "      return 200 '{\"accepted\":1,\"duplicates\":0}'; } } }\n";
  // exec: the PID held is nginx's master, which SIGTERM stops with its workers.
  const proc::Child child =
      proc::Start({"/bin/sh", "-c",
                   "echo listening on 127.0.0.1:" + std::to_string(port) + "; exec " + nginx +
                       " -p " + dir + " -e " + dir + "/nginx.err -c " + conf});
  if (child.pid <= 0) return {};
  for (int tries = 0; tries < 1000; ++tries) {  // until it accepts, at most ~10 s
    httplib::Client c("127.0.0.1", port);
    if (auto r = c.Get("/"); r && r->status == 200) return {child.pid, port};
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::fprintf(stderr, "http_bench: nginx did not answer; see %s/nginx.err\n", dir.c_str());
  proc::Stop(child.pid, SIGTERM);
  return {};
}

void Row(const char* name, const Load& l, const Load* base, const char* unit, double per_request,
         const Load* nginx) {
  std::printf("  %-34s %10.0f %-10s", name, l.rate() * per_request, unit);
  if (l.rate_hi > l.rate_lo * 1.005)
    std::printf(" (%.0f-%.0f)", l.rate_lo * per_request, l.rate_hi * per_request);
  std::printf("  p50 %6.2f ms  p99 %6.2f ms  errors %ld", l.p50_ms, l.p99_ms, l.errors);
  if (l.server_cpu_s > 0 && l.requests > 0) {
    const double n = static_cast<double>(l.requests) * per_request / 1e6;
    std::printf("  cpu/%s %.1f + client %.1f us", per_request == 1.0 ? "req" : "item",
                l.server_cpu_s / n, l.client_cpu_s / n);
  }
  if (base != nullptr) {
    std::printf("   | rate %.0f%% of minimal, p99 %.2fx", 100.0 * l.rate() / base->rate(),
                base->p99_ms > 0 ? l.p99_ms / base->p99_ms : 0.0);
  }
  if (nginx != nullptr) {
    std::printf(" | %.0f%% of nginx, p99 %.2fx", 100.0 * l.rate() / nginx->rate(),
                nginx->p99_ms > 0 ? l.p99_ms / nginx->p99_ms : 0.0);
  }
  std::printf("\n");
  std::fflush(stdout);
}

}  // namespace a3p::bench
