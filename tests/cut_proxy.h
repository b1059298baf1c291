// CutProxy: a TCP proxy on a loopback port in front of a server, that cuts a connection once at
// a chosen point of what the client sends: the first time the client's bytes contain `marker`,
// it either drops that chunk (the server never gets it), or forwards it and then closes the
// client's side before the server's answer comes back — and the server's side too (the server
// sees the client gone) or not (the server's session lives on, idle, until the proxy ends).
// Later connections are forwarded untouched.
// For tests of what a client does when its connection dies at a point of a protocol (a
// PostgreSQL COMMIT: store_test.cc).
//
// Thread safety: the proxy runs on its own thread; cut() may be read from any.
#pragma once

#include <atomic>
#include <string>
#include <thread>

namespace a3p::test {

class CutProxy {
 public:
  enum class Cut { kBeforeMarker, kAfterMarker, kAfterMarkerServerKept };
  CutProxy(int server_port, std::string marker, Cut how);
  ~CutProxy();  // stops the thread, closes every socket
  CutProxy(const CutProxy&) = delete;
  CutProxy& operator=(const CutProxy&) = delete;

  int port() const { return port_; }
  bool cut() const { return cut_.load(); }  // whether the cut happened

 private:
  void Run();

  const int server_port_;
  const std::string marker_;
  const Cut how_;
  int listener_ = -1;
  int port_ = 0;
  int wake_[2] = {-1, -1};  // a pipe: the destructor's stop
  std::atomic<bool> cut_{false};
  std::thread thread_;
};

}  // namespace a3p::test
