#include "bench/child_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>

namespace a3p::proc {

Child Start(const std::vector<std::string>& args, const std::string& log, double timeout_s) {
  Child child;
  int out[2];
  if (args.empty() || ::pipe2(out, O_CLOEXEC) != 0) return child;
  std::vector<std::string> argv_text = args;
  std::vector<char*> argv;
  for (std::string& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string err = log.empty() ? "/dev/null" : log;
  child.pid = ::fork();
  if (child.pid < 0) {
    ::close(out[0]);
    ::close(out[1]);
    child.pid = -1;
    return child;
  }
  if (child.pid == 0) {
    ::dup2(out[1], STDOUT_FILENO);
    const int fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) ::dup2(fd, STDERR_FILENO);
    ::execv(argv[0], argv.data());
    std::_Exit(127);
  }
  ::close(out[1]);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  bool done = false;
  while (!done) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          end - std::chrono::steady_clock::now())
                          .count();
    pollfd p{out[0], POLLIN, 0};
    if (left <= 0 || ::poll(&p, 1, static_cast<int>(left)) <= 0) break;
    char c;
    if (::read(out[0], &c, 1) != 1) break;
    if (c == '\n') {
      done = true;
    } else {
      child.first_line += c;
    }
  }
  ::close(out[0]);
  if (!done) {
    Stop(child.pid, SIGKILL);
    child.pid = -1;
    return child;
  }
  if (const auto colon = child.first_line.rfind(':'); colon != std::string::npos) {
    child.port = std::atoi(child.first_line.c_str() + colon + 1);
  }
  return child;
}

int Stop(pid_t pid, int sig) {
  if (pid <= 0) return -1;
  ::kill(pid, sig);
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace a3p::proc
