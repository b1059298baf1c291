// Metrics in the Prometheus text format (version 0.0.4): request counts by route, method and
// status, request latency, and the writer's commit latency and group size, as histograms; the
// bounded per-task series and the build's identity.
//
// Thread safety: safe for concurrent use.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <vector>

namespace a3p::server {

// The shortest text that reads back as `v` ("0.005", not "0.0050000000000000001"), as
// Prometheus' own clients write values and bucket bounds: queries match le="0.005" literally.
std::string MetricNumber(double v);

class Histogram {
 public:
  explicit Histogram(std::vector<double> bounds);
  void Observe(double v);
  // Appends the series `name{labels,le=...}`, `_sum`, `_count`.
  void Render(const std::string& name, const std::string& labels, std::string* out) const;

 private:
  std::vector<double> bounds_;
  std::vector<std::uint64_t> counts_;  // per bucket, the last is +Inf
  double sum_ = 0.0;
  std::uint64_t count_ = 0;
  mutable std::mutex mu_;
};

class Metrics {
 public:
  Metrics();
  void Request(const std::string& route, const std::string& method, int status, double seconds);
  void Commit(double seconds, double rows);
  // Requests being handled now (a scrape counts itself): a3p_http_requests_in_flight.
  void Began() { in_flight_.fetch_add(1, std::memory_order_relaxed); }
  void Ended() { in_flight_.fetch_sub(1, std::memory_order_relaxed); }
  int in_flight() const { return in_flight_.load(std::memory_order_relaxed); }
  // The transport's connection counts (a3p_connections_*); set once, before serving.
  struct Connections {
    int open = 0, idle = 0;
    std::int64_t shed = 0;
    int max = 0;
  };
  std::function<Connections()> connections = [] { return Connections{}; };
  // Tasks whose first-asked answers are still to be computed ahead (AnswerWarmer).
  std::function<std::size_t()> warming = [] { return std::size_t{0}; };
  // Renders every series; `gauges` are name -> value pairs appended as they are.
  std::string Render(const std::vector<std::tuple<std::string, std::string, double>>& gauges) const;

  struct TaskSeries {
    std::string robot, task;
    std::int64_t outcomes = 0, entries = 0;
  };
  // Appends a3p_task_outcomes and a3p_task_entries{robot,task} for `tasks` (the caller bounds
  // them: a series per task of a large fleet would swamp the scraper).
  static void RenderTasks(const std::vector<TaskSeries>& tasks, std::string* out);
  // a3p_build_info{version,compiler} 1.
  static std::string BuildInfo(const std::string& version, const std::string& compiler);
  // A label value in the text format's escaping (backslash, quote, newline).
  static std::string LabelValue(const std::string& v);

 private:
  mutable std::mutex mu_;
  std::map<std::tuple<std::string, std::string, int>, std::uint64_t> requests_;
  std::map<std::string, std::unique_ptr<Histogram>> latency_;  // per route
  Histogram commit_seconds_;
  Histogram commit_rows_;
  std::atomic<int> in_flight_{0};
};

}  // namespace a3p::server
