// Metrics in the Prometheus text format (version 0.0.4): request counts by route, method and
// status, request latency, and the writer's commit latency and group size, as histograms.
//
// Thread safety: safe for concurrent use.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <vector>

namespace a3p::server {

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
  // Renders every series; `gauges` are name -> value pairs appended as they are.
  std::string Render(const std::vector<std::tuple<std::string, std::string, double>>& gauges) const;

 private:
  mutable std::mutex mu_;
  std::map<std::tuple<std::string, std::string, int>, std::uint64_t> requests_;
  std::map<std::string, std::unique_ptr<Histogram>> latency_;  // per route
  Histogram commit_seconds_;
  Histogram commit_rows_;
};

}  // namespace a3p::server
