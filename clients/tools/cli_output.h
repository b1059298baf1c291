// How the a3p CLI ends: its exit codes, and a failure told the way the caller asked — text on
// stderr, or with --json the problem+json on stdout (the daemon's own, or one made here for what
// went wrong before an answer: an unreachable daemon, an unreadable file).
#pragma once

#include <cstdio>
#include <string>

#include "a3p/status.h"

namespace a3p::tools {

// The exit codes, documented in `a3p --help` and docs/clients.md.
enum Exit : int {
  kDone = 0,
  kUsage = 2,        // the command line is wrong
  kUnreachable = 3,  // no answer from the daemon
  kRefused = 4,      // the daemon refused the request (4xx)
  kDaemonError = 5,  // the daemon failed (5xx)
  kLocalFile = 6,    // a local file (or stdin) could not be read
  kPartial = 7,      // an import in skip mode left rows out (listed)
};

class Output {
 public:
  explicit Output(bool json) : json_(json) {}
  bool json() const { return json_; }

  // Keeps the body of the daemon's last refusal (ClientOptions::on_problem).
  void Problem(int status, const std::string& body);
  // Tells the failure `s` and returns its exit code.
  int Fail(const Status& s);
  // A local file that cannot be read (or, `write`, written): kLocalFile.
  int FileError(const std::string& path, const std::string& why, bool write = false);
  // Prints a successful answer: as it is with --json, otherwise `text()`'s lines.
  template <typename F>
  int Answer(const std::string& body, F&& text) {
    if (json_) {
      if (body.empty()) return kDone;  // 204: nothing to print
      std::fputs(body.c_str(), stdout);
      if (body.empty() || body.back() != '\n') std::fputc('\n', stdout);
      return kDone;
    }
    text();
    return kDone;
  }

 private:
  bool json_;
  int problem_status_ = 0;
  std::string problem_body_;
};

}  // namespace a3p::tools
