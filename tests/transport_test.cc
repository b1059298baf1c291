// The transport against misbehaving clients (docs/ops.md, "Connections"): slow headers, endless
// headers, framing a proxy could read differently, bodies shorter than they claim or over the
// limit, connection floods, and a stop while all of that is going on. Each test states the bound it
// checks; the daemons run with short deadlines so that the suite stays quick.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <thread>
#include <vector>

#include "tests/daemon.h"
#include "tests/raw_conn.h"

namespace a3p::testing {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

const std::string kPost =
    "POST /v1/robots/r1/tasks/t/outcomes HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n";
const std::string kOutcome = R"({"state":"S","approach":"a","duration":3})";

double Seconds(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// One request on a fresh connection from `from` (asking the daemon to close after it, so the
// answer ends with the connection); its status and how long it took.
std::pair<int, double> Timed(int port, const char* from, const std::string& request) {
  const auto t0 = Clock::now();
  RawConn c(port, from);
  std::string r = request;
  r.insert(r.find("\r\n") + 2, "Connection: close\r\n");
  if (!c.ok() || !c.Send(r)) return {0, Seconds(t0)};
  const std::string answer = c.ReadAll(milliseconds(5000));
  return {RawConn::Status(answer), Seconds(t0)};
}

double P99(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, v.size() * 99 / 100)];
}

// 100 healthz and 100 posts from 127.0.0.2, each on a connection of its own: their seconds.
std::pair<std::vector<double>, std::vector<double>> HealthAndPostSeconds(int port) {
  std::vector<double> health, post;
  for (int i = 0; i < 100; ++i) {
    const auto h = Timed(port, "127.0.0.2", "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
    EXPECT_EQ(h.first, 200);
    health.push_back(h.second);
    const auto p =
        Timed(port, "127.0.0.2",
              kPost + "Content-Length: " + std::to_string(kOutcome.size()) + "\r\n\r\n" + kOutcome);
    EXPECT_EQ(p.first, 200);
    post.push_back(p.second);
  }
  return {health, post};
}

TEST(TransportTest, SlowHeadersFromOneAddressStarveNoOther) {
  TempDir dir;
  Daemon d(dir.Db(), {"--header-timeout", "3", "--no-request-log"});
  // 200 connections from 127.0.0.1 trickling header bytes (the per-read timeout never fires).
  std::vector<std::unique_ptr<RawConn>> slow;
  for (int i = 0; i < 200; ++i) {
    slow.push_back(std::make_unique<RawConn>(d.port(), "127.0.0.1"));
    ASSERT_TRUE(slow.back()->ok());
    slow.back()->Send("GET /healthz HTTP/1.1\r\n");
  }
  std::atomic<bool> done{false};
  std::thread trickle([&] {
    for (int round = 0; round < 40 && !done; ++round) {
      for (auto& c : slow) c->Send("X");
      std::this_thread::sleep_for(milliseconds(100));
    }
  });
  const auto [health, post] = HealthAndPostSeconds(d.port());
  // 100 ms: far above a request's own cost on loopback (about 1 ms), far below a 3 s stall; under
  // the sanitizers (scripts/check-sanitized.sh sets A3P_SANITIZED), where every request costs
  // several times more, the run checks the behaviour with a bound of 1 s.
  const double bound = std::getenv("A3P_SANITIZED") != nullptr ? 1.0 : 0.100;
  std::printf("p99 under 200 trickling connections: healthz %.1f ms, post %.1f ms\n",
              P99(health) * 1e3, P99(post) * 1e3);
  EXPECT_LT(P99(health), bound) << "healthz p99";
  EXPECT_LT(P99(post), bound) << "post p99";
  // Past the per-address cap (64) the flood was answered 429 at once (and closed after a short
  // lingering close); the rest are cut at the header deadline (3 s) however they trickle.
  int refused = 0;
  for (auto& c : slow) refused += RawConn::Status(c->ReadAnswer(milliseconds(1))) == 429 ? 1 : 0;
  EXPECT_GE(refused, 200 - 64);
  // Each is closed by the header deadline (3 s) plus a generous second; waited for one by one.
  const auto cut_by = Clock::now() + milliseconds(4500);
  int cut = 0;
  for (auto& c : slow) {
    const auto left = std::chrono::duration_cast<milliseconds>(cut_by - Clock::now());
    cut += c->ClosedWithin(std::max(left, milliseconds(0))) ? 1 : 0;
  }
  EXPECT_EQ(cut, 200) << "a trickling connection outlived the header deadline";
  done = true;
  trickle.join();
}

TEST(TransportTest, HeadersOverTheirLimitsAre431AndCostNoMemory) {
  TempDir dir;
  Daemon d(dir.Db(), {"--no-request-log"});
  {
    std::string req = "GET /healthz HTTP/1.1\r\nHost: x\r\n";
    for (int i = 0; i < 150; ++i) req += "X-" + std::to_string(i) + ": y\r\n";
    const auto r = Timed(d.port(), "127.0.0.1", req + "\r\n");
    EXPECT_EQ(r.first, 431) << "150 header lines";
  }
  // 4 connections each sending ~26 MB of short header lines: refused after 64 KiB, the rest is
  // drained (lingering close, at most 2 s) and dropped, not kept.
  const long before = ResidentKb(d.pid());
  const auto t0 = Clock::now();
  std::vector<std::thread> floods;
  for (int k = 0; k < 4; ++k) {
    floods.emplace_back([&] {
      RawConn c(d.port());
      c.Send("GET /healthz HTTP/1.1\r\n");
      std::string chunk;
      for (int i = 0; i < 4096; ++i) chunk += "X-a: b\r\n";
      for (int i = 0; i < 800 && c.Send(chunk); ++i) {
      }
    });
  }
  for (std::thread& t : floods) t.join();
  const long after = ResidentKb(d.pid());
  EXPECT_LT(Seconds(t0), 10.0) << "the daemon kept reading endless headers";
  EXPECT_LT(after - before, 20 * 1024) << "RSS grew from " << before << " kB to " << after;
  EXPECT_EQ(Timed(d.port(), "127.0.0.1", "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n").first, 200);
}

TEST(TransportTest, FramingAProxyCouldReadOtherwiseIsRefused) {
  TempDir dir;
  Daemon d(dir.Db(), {"--no-request-log"});
  const std::string chunked =
      "2a\r\n" + std::string(R"({"state":"S","approach":"a","duration":3}  )").substr(0, 42) +
      "\r\n0\r\n\r\n";
  for (const std::string& framing :
       {std::string("Content-Length: 5\r\nTransfer-Encoding: chunked\r\n"),
        std::string("Transfer-Encoding: gzip, chunked\r\n"),
        std::string("Content-Length: 42\r\nContent-Length: 42\r\n")}) {
    SCOPED_TRACE(framing);
    const auto r = Timed(d.port(), "127.0.0.1", kPost + framing + "\r\n" + chunked);
    EXPECT_EQ(r.first, 400);
  }
  Api api(d.port());
  EXPECT_EQ(api.Get("/v1/robots/r1/tasks/t/table").status, 404) << "a smuggled body was stored";
}

TEST(TransportTest, ABodyShorterThanItsLengthIsNeverStored) {
  TempDir dir;
  Daemon d(dir.Db(), {"--body-timeout", "2", "--no-request-log"});
  const std::string head = kPost + "Content-Length: 100\r\n\r\n" + kOutcome;
  {  // the client closes its side: 400 at once
    RawConn c(d.port());
    c.Send(head);
    c.FinishSending();
    const std::string answer = c.ReadAll(milliseconds(5000));
    EXPECT_EQ(RawConn::Status(answer), 400) << answer;
  }
  {  // the client waits: 408 at the body deadline
    const auto t0 = Clock::now();
    RawConn c(d.port());
    c.Send(head);
    const std::string answer = c.ReadAll(milliseconds(6000));
    EXPECT_EQ(RawConn::Status(answer), 408) << answer;
    EXPECT_LT(Seconds(t0), 4.0);
  }
  Api api(d.port());
  EXPECT_EQ(api.Get("/v1/robots/r1/tasks/t/table").status, 404) << "a short body was stored";
}

TEST(TransportTest, AClientThatSendsItsWholeOversizedBodyReads413) {
  TempDir dir;
  Daemon d(dir.Db(), {"--max-body", "1000000", "--no-request-log"});
  const std::string body(3 << 20, ' ');
  // As urllib and requests do: send everything, then read. 80 MiB too: the lingering close
  // drains for as long as the client keeps sending (up to 30 s), not up to a byte count.
  for (const std::size_t size : {body.size(), std::size_t{80} << 20}) {
    SCOPED_TRACE(size);
    RawConn c(d.port());
    ASSERT_TRUE(c.Send(kPost + "Content-Length: " + std::to_string(size) + "\r\n\r\n"));
    for (std::size_t sent = 0; sent < size; sent += body.size()) {
      ASSERT_TRUE(c.Send(body.substr(0, std::min(body.size(), size - sent))))
          << "the daemon reset the connection before the body was sent, at " << sent;
    }
    const std::string answer = c.ReadAll(milliseconds(5000));
    EXPECT_EQ(RawConn::Status(answer), 413) << answer.substr(0, 200);
  }
  // Python's own client, when there is one.
  if (std::system("python3 -c 'import urllib' 2>/dev/null") == 0) {
    const std::string cmd =
        "python3 -c \"import urllib.request as u, urllib.error as e\n"
        "r = u.Request('http://127.0.0.1:" +
        std::to_string(d.port()) +
        "/v1/robots/r1/tasks/t/outcomes', data=b' ' * 3000000, "
        "headers={'Content-Type': 'application/json'})\n"
        "try:\n  u.urlopen(r)\nexcept e.HTTPError as x:\n  raise SystemExit(0 if x.code == 413 "
        "else 1)\n"
        "raise SystemExit(2)\"";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << "urllib did not read a 413";
  }
}

// A metric read on a connection of its own, closed after it (it takes a place only while it asks).
double Metric(int port, const std::string& name) {
  RawConn c(port, "127.0.0.2");
  if (!c.ok() || !c.Send("GET /metrics HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"))
    return -1;
  return MetricValue(c.ReadAll(milliseconds(5000)), name);
}

// Waits until `name` is at least `want`, at most `seconds`.
bool MetricReaches(int port, const std::string& name, double want, double seconds) {
  const auto give_up = Clock::now() + std::chrono::duration<double>(seconds);
  while (Metric(port, name) < want) {
    if (Clock::now() > give_up) return false;
    std::this_thread::yield();
  }
  return true;
}

// The head of a post whose body never comes: it holds a worker until the body deadline.
const std::string kHangingPost = kPost + "Content-Length: 100\r\n\r\n";

// Whether the metric falls to `want` or below within `seconds`.
bool MetricFallsTo(int port, const std::string& name, double want, double seconds) {
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    const double v = Metric(port, name);
    if (v >= 0 && v <= want) return true;
    std::this_thread::yield();
  }
  return false;
}

TEST(TransportTest, AClientThatAsksToContinueIsToldBeforeItSendsTheBody) {
  TempDir dir;
  Daemon d(dir.Db(), {"--no-request-log"});
  RawConn c(d.port(), "127.0.0.2");
  ASSERT_TRUE(c.Send(kPost + "Expect: 100-continue\r\nContent-Length: " +
                     std::to_string(kOutcome.size()) + "\r\n\r\n"));
  // curl waits 1 s for it, other clients until their own deadline: it must come at once.
  const std::string interim = c.ReadAll(milliseconds(1000));
  EXPECT_EQ(interim.rfind("HTTP/1.1 100 Continue\r\n", 0), 0u) << interim;
  ASSERT_TRUE(c.Send(kOutcome));
  EXPECT_EQ(RawConn::Status(c.ReadAll(milliseconds(2000))), 200);
}

TEST(TransportTest, AFullPoolStillAnswersAndStopsInSeconds) {
  TempDir dir;
  Daemon d(dir.Db(),
           {"--threads", "2", "--max-workers", "12", "--body-timeout", "30", "--no-request-log"});
  std::vector<std::unique_ptr<RawConn>> held;
  for (int i = 0; i < 8; ++i) {  // from several addresses, past the 2 kept workers
    held.push_back(std::make_unique<RawConn>(d.port(), i % 2 ? "127.0.0.3" : "127.0.0.4"));
    held.back()->Send(kHangingPost);
  }
  // Until a worker holds each of them (the metrics' own request is the ninth).
  const auto give_up = Clock::now() + std::chrono::seconds(10);
  for (;;) {
    RawConn c(d.port(), "127.0.0.2");
    c.Send("GET /metrics HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
    const std::string m = c.ReadAll(milliseconds(5000));
    if (MetricValue(m, "a3p_connections_open") - MetricValue(m, "a3p_connections_idle") >= 9) break;
    ASSERT_LT(Clock::now(), give_up) << "the requests were never taken";
  }
  const auto h = Timed(d.port(), "127.0.0.2", "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(h.first, 200);
  EXPECT_LT(h.second, 0.5);
  for (int i = 0; i < 6; ++i) {  // past --max-workers: 503 at once
    held.push_back(std::make_unique<RawConn>(d.port(), "127.0.0.5"));
    held.back()->Send(kHangingPost);
  }
  // Two of the six find no worker (which two is the order their heads reached the daemon); a
  // third may, when the worker that answered the health check has sent its answer but not yet
  // gone back to the pool (a window a slow, sanitized build makes wide).
  int refused = 0;
  for (std::size_t i = 8; i < held.size(); ++i) {
    refused += RawConn::Status(held[i]->ReadAll(milliseconds(300))) == 503 ? 1 : 0;
  }
  EXPECT_GE(refused, 1) << "past --max-workers: 503 at once";
  EXPECT_LE(refused, 3) << "only past --max-workers";
  const auto t0 = Clock::now();
  EXPECT_EQ(d.Stop(), 0);
  EXPECT_LT(Seconds(t0), 5.0) << "SIGTERM waited for busy connections";
}

TEST(TransportTest, AtTheConnectionCapTheLongestSilentMakesRoomNeverOneSending) {
  TempDir dir;
  Daemon d(dir.Db(), {"--max-connections", "20", "--header-timeout", "30", "--no-request-log"});
  std::vector<std::unique_ptr<RawConn>> sending, silent;
  for (int i = 0; i < 12; ++i) {
    sending.push_back(std::make_unique<RawConn>(d.port(), "127.0.0.3"));
    ASSERT_TRUE(sending.back()->Send("GET /healthz HTTP/1.1\r\n"));
  }
  for (int i = 0; i < 8; ++i) silent.push_back(std::make_unique<RawConn>(d.port(), "127.0.0.4"));
  // 20 held: the next one makes room. (A metrics request closed just before may still be
  // lingering; its place goes first, uncounted: so newcomers come until one is shed.)
  for (int i = 0; i < 10 && Metric(d.port(), "a3p_connections_shed_total") < 1; ++i)
    silent.push_back(std::make_unique<RawConn>(d.port(), "127.0.0.4"));
  ASSERT_TRUE(MetricReaches(d.port(), "a3p_connections_shed_total", 1, 10));
  // Silent ones made room (which is oldest is the daemon's order of taking them, not quite the
  // order they connected in); every one sending a request is still open.
  const double shed = Metric(d.port(), "a3p_connections_shed_total");
  int closed = 0;
  for (auto& c : silent) closed += c->ClosedWithin(milliseconds(closed < shed ? 2000 : 0)) ? 1 : 0;
  EXPECT_EQ(closed, shed) << "each shed connection is a silent one";
  for (auto& c : sending) EXPECT_FALSE(c->ClosedWithin(milliseconds(0)));
  const auto h = Timed(d.port(), "127.0.0.2", "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(h.first, 200);
  // Every place held by a client sending a request: a newcomer gets 503, nobody is cut.
  silent.clear();
  ASSERT_TRUE(MetricFallsTo(d.port(), "a3p_connections_open", 13, 10));
  // Each of 8 more is served a request first, so that it is surely counted before the next
  // connects (the daemon admits connections that arrive together in no set order), then sends
  // part of its next. One may find a place not yet freed (503): it tries again.
  std::vector<std::unique_ptr<RawConn>> late;
  for (int tries = 0; late.size() < 8 && tries < 100; ++tries) {
    auto c = std::make_unique<RawConn>(d.port(), "127.0.0.5");
    ASSERT_TRUE(c->Send("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n"));
    if (RawConn::Status(c->ReadAnswer(milliseconds(5000))) != 200) continue;
    ASSERT_TRUE(c->Send("GET /healthz HTTP/1.1\r\n"));
    late.push_back(std::move(c));
  }
  ASSERT_EQ(late.size(), 8u);
  // All 20 places are held by clients sending a request: 503 at once.
  const auto refused = Timed(d.port(), "127.0.0.2", "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(refused.first, 503) << "answered in " << refused.second << " s";
  EXPECT_LT(refused.second, 1.0);
  for (auto& c : sending) EXPECT_FALSE(c->ClosedWithin(milliseconds(0)));
}

// A refused newcomer reads why even when its request arrives after the answer went out (a slow
// link, a loaded client): the daemon closes it lingering, never with its request unread, which
// would reset the connection and could destroy the answer. Refusals hold no place.
TEST(TransportTest, ARefusedClientReadsWhyWhenItsRequestComesAfterTheAnswer) {
  TempDir dir;
  Daemon d(dir.Db(), {"--max-connections", "4", "--max-connections-per-client", "2",
                      "--header-timeout", "30", "--no-request-log"});
  std::vector<std::unique_ptr<RawConn>> held;
  // A client served once (so surely counted before the next connects: the daemon admits
  // connections that arrive together in no set order), now sending part of its next request.
  const auto hold = [&](const char* from) {
    held.push_back(std::make_unique<RawConn>(d.port(), from));
    RawConn& c = *held.back();
    return c.Send("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n") &&
           RawConn::Status(c.ReadAnswer(milliseconds(5000))) == 200 &&
           c.Send("GET /healthz HTTP/1.1\r\n");
  };
  // Each refused client stays open (its connection lingering in the daemon, holding no place)
  // while the next one comes: ending one early would make no room.
  std::vector<std::unique_ptr<RawConn>> refused;
  const auto late = [&](const char* from) {
    refused.push_back(std::make_unique<RawConn>(d.port(), from));
    RawConn& c = *refused.back();
    if (!c.ok()) return "no connection: " + std::string(std::strerror(c.error()));
    if (!c.ReadableWithin(milliseconds(5000))) return std::string("no answer");
    // The client's kernel holds the answer; the request follows, then a pause.
    if (!c.Send("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")) return std::string("reset");
    return c.ReadAll(milliseconds(5000));
  };
  ASSERT_TRUE(hold("127.0.0.6"));
  ASSERT_TRUE(hold("127.0.0.6"));
  for (int i = 0; i < 2; ++i) {
    const std::string answer = late("127.0.0.6");
    EXPECT_EQ(RawConn::Status(answer), 429) << answer;
  }
  ASSERT_TRUE(hold("127.0.0.7"));
  ASSERT_TRUE(hold("127.0.0.7"));
  // Four open, each sending a request: a newcomer is refused, and no sender is cut.
  for (int i = 0; i < 2; ++i) {
    const std::string answer = late("127.0.0.8");
    EXPECT_EQ(RawConn::Status(answer), 503) << answer;
    EXPECT_NE(answer.find("connection limit"), std::string::npos) << answer;
  }
  for (auto& c : held) EXPECT_FALSE(c->ClosedWithin(milliseconds(0)));
  // Once the senders finish, the refused ones held no place: a newcomer is served.
  for (auto& c : held) ASSERT_TRUE(c->Send("Host: x\r\nConnection: close\r\n\r\n"));
  for (auto& c : held) EXPECT_EQ(RawConn::Status(c->ReadAll(milliseconds(5000))), 200);
  held.clear();
  ASSERT_TRUE(MetricFallsTo(d.port(), "a3p_connections_open", 1, 10));
  EXPECT_EQ(Timed(d.port(), "127.0.0.8", "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n").first, 200);
}

TEST(TransportTest, TenThousandIdleConnectionsLeaveOthersAnsweredAtOnce) {
  // The test holds its side of every connection too.
  rlimit lim{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &lim), 0);
  lim.rlim_cur = lim.rlim_max;
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &lim), 0);
  constexpr int kAddresses = 200, kEach = 50;  // under the per-address cap of 64
  if (lim.rlim_cur < kAddresses * kEach + 512) GTEST_SKIP() << "open-file limit too low";
  TempDir dir;
  Daemon d(dir.Db(), {"--header-timeout", "60", "--no-request-log"});
  const long rss0 = ResidentKb(d.pid());
  std::vector<std::unique_ptr<RawConn>> idle;
  for (int i = 0; i < kAddresses * kEach; ++i) {
    const std::string from = "127.0.1." + std::to_string(1 + i % kAddresses);
    idle.push_back(std::make_unique<RawConn>(d.port(), from.c_str()));
    ASSERT_TRUE(idle.back()->ok()) << i;
    if (i % 4 == 0) idle.back()->Send("GET /healthz HTTP/1.1\r\nHost: x\r\n");  // a head cut
  }
  ASSERT_TRUE(MetricReaches(d.port(), "a3p_connections_idle", kAddresses * kEach, 60))
      << "the connections were never all taken";
  const long rss1 = ResidentKb(d.pid());
  const auto [health, post] = HealthAndPostSeconds(d.port());
  std::printf("%d idle connections: healthz p99 %.1f ms, post p99 %.1f ms, %.2f KiB each\n",
              kAddresses * kEach, P99(health) * 1e3, P99(post) * 1e3,
              static_cast<double>(rss1 - rss0) / (kAddresses * kEach));
  // A generous bound (a request costs about 1 ms here): far below what a daemon out of threads
  // shows (seconds, until the header deadline).
  const double bound = std::getenv("A3P_SANITIZED") != nullptr ? 2.0 : 0.5;
  EXPECT_LT(P99(health), bound);
  EXPECT_LT(P99(post), bound);
  EXPECT_EQ(Metric(d.port(), "a3p_connections_shed_total"), 0);
  const auto t0 = Clock::now();
  EXPECT_EQ(d.Stop(), 0);
  EXPECT_LT(Seconds(t0), 5.0) << "SIGTERM waited for idle connections";
}

}  // namespace
}  // namespace a3p::testing
