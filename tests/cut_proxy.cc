#include "tests/cut_proxy.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <string_view>
#include <vector>

namespace a3p::test {
namespace {

int Connect(int port) {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(s);
    return -1;
  }
  return s;
}

bool WriteAll(int fd, const char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::send(fd, p, n, MSG_NOSIGNAL);
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

}  // namespace

CutProxy::CutProxy(int server_port, std::string marker, Cut how)
    : server_port_(server_port), marker_(std::move(marker)), how_(how) {
  listener_ = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t n = sizeof a;
  if (::bind(listener_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::listen(listener_, 16) == 0 &&
      ::getsockname(listener_, reinterpret_cast<sockaddr*>(&a), &n) == 0) {
    port_ = ntohs(a.sin_port);
  }
  if (::pipe(wake_) != 0) wake_[0] = wake_[1] = -1;
  thread_ = std::thread([this] { Run(); });
}

CutProxy::~CutProxy() {
  if (wake_[1] >= 0) (void)::write(wake_[1], "x", 1);
  thread_.join();
  for (int fd : {listener_, wake_[0], wake_[1]}) {
    if (fd >= 0) ::close(fd);
  }
}

void CutProxy::Run() {
  // `client` < 0: cut after the marker; the server's answer is read and dropped until it closes
  // (a close with its bytes unread would be a reset, which can destroy what it was sent).
  struct Pair {
    int client, server;
  };
  std::vector<Pair> pairs;
  std::vector<char> buf(1 << 16);
  for (;;) {
    std::vector<pollfd> fds{{wake_[0], POLLIN, 0}, {listener_, POLLIN, 0}};
    for (const Pair& p : pairs) {
      fds.push_back({p.client, static_cast<short>(p.client >= 0 ? POLLIN : 0), 0});
      fds.push_back({p.server, POLLIN, 0});
    }
    if (::poll(fds.data(), fds.size(), -1) < 0) continue;
    if (fds[0].revents != 0) break;
    if (fds[1].revents & POLLIN) {
      const int c = ::accept(listener_, nullptr, nullptr);
      const int s = c < 0 ? -1 : Connect(server_port_);
      if (s < 0) {
        if (c >= 0) ::close(c);
      } else {
        pairs.push_back({c, s});
      }
    }
    std::vector<std::size_t> closed;
    // (a pair accepted in this round has no poll entry yet)
    for (std::size_t i = 0; i < pairs.size() && 3 + 2 * i < fds.size(); ++i) {
      Pair& p = pairs[i];
      bool done = false;
      for (const bool from_client : {true, false}) {
        const pollfd& f = fds[2 + 2 * i + (from_client ? 0 : 1)];
        if (done || f.fd < 0 || (f.revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
        const ssize_t n = ::recv(f.fd, buf.data(), buf.size(), 0);
        if (n <= 0) {
          done = true;
          continue;
        }
        const std::string_view chunk(buf.data(), static_cast<std::size_t>(n));
        if (!from_client && p.client < 0) continue;  // the answer nobody gets
        if (from_client && !cut_.load() && chunk.find(marker_) != std::string_view::npos) {
          cut_ = true;
          ::close(p.client);
          p.client = -1;
          if (how_ == Cut::kBeforeMarker) {
            done = true;
          } else {
            (void)WriteAll(p.server, chunk.data(), chunk.size());
            if (how_ == Cut::kAfterMarker) ::shutdown(p.server, SHUT_WR);
          }
          continue;
        }
        if (!WriteAll(from_client ? p.server : p.client, chunk.data(), chunk.size())) done = true;
      }
      if (done) closed.push_back(i);
    }
    for (auto it = closed.rbegin(); it != closed.rend(); ++it) {
      if (pairs[*it].client >= 0) ::close(pairs[*it].client);
      ::close(pairs[*it].server);
      pairs.erase(pairs.begin() + static_cast<std::ptrdiff_t>(*it));
    }
  }
  for (const Pair& p : pairs) {
    if (p.client >= 0) ::close(p.client);
    ::close(p.server);
  }
}

}  // namespace a3p::test
