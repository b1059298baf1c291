// The process_* series every Prometheus exporter gives (CPU, memory, file descriptors, start
// time), read from /proc and getrusage at scrape time, in the text format's lines.
#pragma once

#include <string>

namespace a3p::server {

// Appends process_cpu_seconds_total, process_resident_memory_bytes,
// process_virtual_memory_bytes, process_open_fds, process_max_fds and
// process_start_time_seconds, each with its HELP and TYPE. A figure the system does not give is
// left out rather than answered as 0.
void AppendProcessMetrics(std::string* out);

}  // namespace a3p::server
