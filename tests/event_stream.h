// A GET /v1/events stream read by a thread of its own until the object goes, for tests that
// wait on what a daemon streams.
#pragma once

#include <httplib.h>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

namespace a3p::testing {

// Reads a /v1/events stream in a thread until told to stop.
class Stream {
 public:
  Stream(int port, httplib::Headers headers = {}, const std::string& query = "")
      : client_("127.0.0.1", port) {
    client_.set_read_timeout(30, 0);
    thread_ = std::thread([this, headers, query] {
      auto r = client_.Get(("/v1/events" + query).c_str(), headers,
                           [this](const httplib::Response& res) {
                             std::lock_guard<std::mutex> l(mu_);
                             status_ = res.status;
                             cv_.notify_all();
                             return true;
                           },
                           [this](const char* data, std::size_t n) {
                             std::lock_guard<std::mutex> l(mu_);
                             text_.append(data, n);
                             cv_.notify_all();
                             return !stop_;
                           });
      std::lock_guard<std::mutex> l(mu_);
      if (!r && status_ == 0) status_ = -1;
      ended_ = true;
      cv_.notify_all();
    });
  }
  ~Stream() {
    {
      std::lock_guard<std::mutex> l(mu_);
      stop_ = true;
    }
    client_.stop();
    thread_.join();
  }
  // Waits (at most `s` seconds) until the text read contains `what`.
  bool WaitFor(const std::string& what, double s = 5) {
    return WaitUntil([&](const std::string& t) { return t.find(what) != std::string::npos; }, s);
  }
  // ... until `done` holds of the text read.
  bool WaitUntil(const std::function<bool(const std::string&)>& done, double s) {
    std::unique_lock<std::mutex> l(mu_);
    return cv_.wait_for(l, std::chrono::duration<double>(s), [&] {
      return done(text_) || ended_;
    }) && done(text_);
  }
  int Status(double s = 5) {
    std::unique_lock<std::mutex> l(mu_);
    cv_.wait_for(l, std::chrono::duration<double>(s), [&] { return status_ != 0 || ended_; });
    return status_;
  }
  std::string text() {
    std::lock_guard<std::mutex> l(mu_);
    return text_;
  }

 private:
  httplib::Client client_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::string text_;
  int status_ = 0;
  bool stop_ = false, ended_ = false;
  std::thread thread_;
};

}  // namespace a3p::testing
