#include "server/http/process_metrics.h"

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "server/http/metrics.h"

namespace a3p::server {
namespace {

void Series(std::string* out, const char* name, const char* type, const char* help, double v) {
  *out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n" +
          name + " " + MetricNumber(v) + "\n";
}

// The process's start, in seconds since the epoch: /proc/self/stat's field 22 (clock ticks
// after boot) plus the boot time of /proc/stat.
double StartTime() {
  std::ifstream stat("/proc/self/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const std::size_t paren = text.rfind(')');  // the command name may hold spaces
  if (paren == std::string::npos) return -1;
  std::istringstream fields(text.substr(paren + 2));
  std::string field;
  // Fields from 3 (state) on; the start time is field 22.
  for (int i = 3; i <= 22 && fields >> field; ++i) {
    if (i < 22) continue;
    std::ifstream boot("/proc/stat");
    for (std::string line; std::getline(boot, line);) {
      if (line.rfind("btime ", 0) == 0) {
        return std::stod(line.substr(6)) +
               std::stod(field) / static_cast<double>(sysconf(_SC_CLK_TCK));
      }
    }
  }
  return -1;
}

}  // namespace

void AppendProcessMetrics(std::string* out) {
  rusage u{};
  if (getrusage(RUSAGE_SELF, &u) == 0) {
    const double cpu = static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
                       static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
    Series(out, "process_cpu_seconds_total", "counter", "User and system CPU time spent.", cpu);
  }
  std::ifstream statm("/proc/self/statm");
  double pages_virtual = 0, pages_resident = 0;
  if (statm >> pages_virtual >> pages_resident) {
    const double page = static_cast<double>(sysconf(_SC_PAGESIZE));
    Series(out, "process_resident_memory_bytes", "gauge", "Resident memory size.",
           pages_resident * page);
    Series(out, "process_virtual_memory_bytes", "gauge", "Virtual memory size.",
           pages_virtual * page);
  }
  std::error_code ec;
  std::size_t fds = 0;
  for (std::filesystem::directory_iterator it("/proc/self/fd", ec), end; !ec && it != end;
       it.increment(ec)) {
    ++fds;
  }
  if (!ec) {
    Series(out, "process_open_fds", "gauge", "Open file descriptors.", static_cast<double>(fds));
  }
  rlimit lim{};
  if (getrlimit(RLIMIT_NOFILE, &lim) == 0 && lim.rlim_cur != RLIM_INFINITY) {
    Series(out, "process_max_fds", "gauge", "The most file descriptors the process may open.",
           static_cast<double>(lim.rlim_cur));
  }
  if (const double start = StartTime(); start > 0) {
    Series(out, "process_start_time_seconds", "gauge",
           "Start time of the process since the epoch, in seconds.", start);
  }
}

}  // namespace a3p::server
