// The socket stream on its own, over a socket pair: what it reads and counts, and every way a
// wait ends (data, the deadline, the I/O timeout, the peer closing, the daemon stopping).
#include "server/net/socket_stream.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <string>

namespace a3p::server {
namespace {

class SocketStreamTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, fds_), 0);
    ::fcntl(fds_[0], F_SETFL, ::fcntl(fds_[0], F_GETFL) | O_NONBLOCK);
    state_.deadline = After(30.0);
  }
  void TearDown() override {
    ::close(fds_[0]);
    if (fds_[1] >= 0) ::close(fds_[1]);
  }
  void Peer(const std::string& bytes) {
    ASSERT_EQ(::send(fds_[1], bytes.data(), bytes.size(), MSG_NOSIGNAL),
              static_cast<ssize_t>(bytes.size()));
  }
  SocketStream Stream(StreamLimits limits = {}) {
    return SocketStream(fds_[0], nullptr, limits, &state_, [this] { return stopping_.load(); });
  }
  std::string ReadAll(SocketStream& s, std::size_t n) {
    std::string out;
    char buf[64];
    while (out.size() < n) {
      const ssize_t got = s.read(buf, sizeof buf);
      if (got <= 0) break;
      out.append(buf, static_cast<std::size_t>(got));
    }
    return out;
  }

  int fds_[2] = {-1, -1};
  ConnState state_;
  std::atomic<bool> stopping_{false};
};

TEST_F(SocketStreamTest, ReadsWhatArrivesAndCountsTheHeadersItGives) {
  SocketStream s = Stream();
  Peer("GET / HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(ReadAll(s, 27), "GET / HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_TRUE(state_.received);
  EXPECT_EQ(state_.header_bytes, 27u);
  EXPECT_EQ(state_.header_lines, 3u);
  state_.phase = ConnState::Phase::kBody;
  Peer("body!");
  EXPECT_EQ(ReadAll(s, 5), "body!");
  EXPECT_EQ(state_.body_bytes, 5u);
  EXPECT_EQ(state_.header_bytes, 27u) << "a body is not counted as headers";
}

TEST_F(SocketStreamTest, HeadersPastTheirByteLimitAreRefused431) {
  SocketStream s = Stream({.io_timeout = 5.0, .max_header_bytes = 100, .max_headers = 100});
  Peer(std::string(150, 'h'));
  char buf[200];
  ssize_t got = 0;
  for (ssize_t n; (n = s.read(buf, 40)) > 0;) got += n;
  EXPECT_LE(got, 100);
  ASSERT_NE(state_.refusal, nullptr);
  EXPECT_EQ(state_.refusal->http, 431);
}

TEST_F(SocketStreamTest, HeadersPastTheirLineLimitAreRefused431) {
  SocketStream s = Stream({.io_timeout = 5.0, .max_header_bytes = 1 << 20, .max_headers = 3});
  Peer("a\nb\nc\nd\ne\nf\n");
  char buf[64];
  while (s.read(buf, 2) > 0) {
  }
  ASSERT_NE(state_.refusal, nullptr);
  EXPECT_EQ(state_.refusal->http, 431);
}

TEST_F(SocketStreamTest, AReadThatWaitsPastTheDeadlineMarksTheRequest408) {
  state_.deadline = After(0.05);
  SocketStream s = Stream();
  char buf[8];
  EXPECT_EQ(s.read(buf, sizeof buf), -1);
  ASSERT_NE(state_.refusal, nullptr);
  EXPECT_EQ(state_.refusal->http, 408);
}

TEST_F(SocketStreamTest, AnIdleReadEndsAtTheIoTimeoutWithoutBlamingTheRequest) {
  SocketStream s = Stream({.io_timeout = 0.05, .max_header_bytes = 1024, .max_headers = 10});
  char buf[8];
  EXPECT_EQ(s.read(buf, sizeof buf), -1);
  EXPECT_EQ(state_.refusal, nullptr) << "the deadline (30 s) has not passed";
}

TEST_F(SocketStreamTest, AWriteToAPeerThatNeverReadsEndsAtTheIoTimeout) {
  SocketStream s = Stream({.io_timeout = 0.05, .max_header_bytes = 1024, .max_headers = 10});
  const std::string chunk(1 << 20, 'x');
  ssize_t written = 0;
  for (int i = 0; i < 64; ++i) {  // far more than a socket pair's buffers hold
    const ssize_t n = s.write(chunk.data(), chunk.size());
    if (n < static_cast<ssize_t>(chunk.size())) {
      written += std::max<ssize_t>(n, 0);
      break;
    }
    written += n;
  }
  EXPECT_LT(written, ssize_t{64} << 20) << "the peer never read, yet everything was written";
}

TEST_F(SocketStreamTest, APeerThatClosesEndsTheStream) {
  SocketStream s = Stream();
  Peer("G");
  EXPECT_EQ(ReadAll(s, 1), "G");
  ::close(fds_[1]);
  fds_[1] = -1;
  char buf[8];
  EXPECT_EQ(s.read(buf, sizeof buf), 0) << "end of stream";
}

TEST_F(SocketStreamTest, AStoppingDaemonEndsReadsAtOnce) {
  SocketStream s = Stream();
  stopping_ = true;
  char buf[8];
  EXPECT_EQ(s.read(buf, sizeof buf), -1);
  EXPECT_EQ(state_.refusal, nullptr);
}

}  // namespace
}  // namespace a3p::server
