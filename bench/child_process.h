// Child processes for the tests and the benches: a program started with its arguments, the first
// line it writes to stdout read (the daemons print "listening on HOST:PORT" once they serve), and
// stopped by its PID. One implementation for tests/daemon.h's a3pd and bench/http_bench's
// servers.
//
// Thread safety: the functions are safe from any thread; a Child is used by one.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace a3p::proc {

struct Child {
  pid_t pid = -1;          // -1: it could not be started, or wrote no line in time (then reaped)
  std::string first_line;  // without its '\n'
  int port = 0;            // the number after first_line's last ':', 0 when there is none
};

// Starts args[0] (a path) with `args`; its stderr is appended to `log` (empty: /dev/null). Waits
// at most `timeout_s` seconds for the first line of its stdout; a child that writes none in time
// is killed and reaped.
Child Start(const std::vector<std::string>& args, const std::string& log = "",
            double timeout_s = 60.0);

// Sends `sig` to the child and reaps it; the exit code, or 128 + the signal that ended it
// (-1 when pid is not a child).
int Stop(pid_t pid, int sig);

}  // namespace a3p::proc
