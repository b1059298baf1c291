#include "server/http/metrics.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>

namespace a3p::server {
namespace {

const std::vector<double> kLatencyBounds{0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                         0.05,   0.1,     0.25,   0.5,   1,      2.5,   10};

}  // namespace

std::string MetricNumber(double v) {
  char buf[32];
  // Whole numbers in full (6300, not 6.3e+03: %g's shortest form would use an exponent).
  if (v == std::floor(v) && std::fabs(v) < 1e15) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
    return buf;
  }
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

Histogram::Histogram(std::vector<double> bounds)
    : bounds_(std::move(bounds)), counts_(bounds_.size() + 1, 0) {}

void Histogram::Observe(double v) {
  std::lock_guard<std::mutex> l(mu_);
  std::size_t i = 0;
  while (i < bounds_.size() && v > bounds_[i]) ++i;
  ++counts_[i];
  sum_ += v;
  ++count_;
}

void Histogram::Render(const std::string& name, const std::string& labels, std::string* out) const {
  std::lock_guard<std::mutex> l(mu_);
  const std::string sep = labels.empty() ? "" : labels + ",";
  std::uint64_t cum = 0;
  for (std::size_t i = 0; i < counts_.size(); ++i) {
    cum += counts_[i];
    const std::string le = i < bounds_.size() ? MetricNumber(bounds_[i]) : "+Inf";
    *out += name + "_bucket{" + sep + "le=\"" + le + "\"} " + std::to_string(cum) + "\n";
  }
  const std::string braces = labels.empty() ? "" : "{" + labels + "}";
  *out += name + "_sum" + braces + " " + MetricNumber(sum_) + "\n";
  *out += name + "_count" + braces + " " + std::to_string(count_) + "\n";
}

Metrics::Metrics()
    : commit_seconds_(kLatencyBounds),
      commit_rows_({1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 4096, 16384, 65536}) {}

void Metrics::Request(const std::string& route, const std::string& method, int status,
                      double seconds) {
  Histogram* h;
  {
    std::lock_guard<std::mutex> l(mu_);
    ++requests_[{route, method, status}];
    auto& slot = latency_[route];
    if (!slot) slot = std::make_unique<Histogram>(kLatencyBounds);
    h = slot.get();
  }
  h->Observe(seconds);
}

void Metrics::Commit(double seconds, double rows) {
  commit_seconds_.Observe(seconds);
  commit_rows_.Observe(rows);
}

std::string Metrics::Render(
    const std::vector<std::tuple<std::string, std::string, double>>& gauges) const {
  std::string out;
  out +=
      "# HELP a3p_http_requests_total HTTP requests by route, method and status.\n"
      "# TYPE a3p_http_requests_total counter\n";
  std::lock_guard<std::mutex> l(mu_);
  for (const auto& [key, n] : requests_) {
    const auto& [route, method, status] = key;
    out += "a3p_http_requests_total{route=\"" + route + "\",method=\"" + method + "\",status=\"" +
           std::to_string(status) + "\"} " + std::to_string(n) + "\n";
  }
  out +=
      "# HELP a3p_http_request_duration_seconds Time to answer a request, by route.\n"
      "# TYPE a3p_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : latency_) {
    h->Render("a3p_http_request_duration_seconds", "route=\"" + route + "\"", &out);
  }
  out +=
      "# HELP a3p_commit_duration_seconds Time of one group commit (insert + COMMIT).\n"
      "# TYPE a3p_commit_duration_seconds histogram\n";
  commit_seconds_.Render("a3p_commit_duration_seconds", "", &out);
  out +=
      "# HELP a3p_commit_batch_rows Outcomes per group commit.\n"
      "# TYPE a3p_commit_batch_rows histogram\n";
  commit_rows_.Render("a3p_commit_batch_rows", "", &out);
  for (const auto& [name, help, value] : gauges) {
    const bool counter = name.ends_with("_total");
    out +=
        "# HELP " + name + " " + help + "\n# TYPE " + name + (counter ? " counter\n" : " gauge\n");
    out += name + " " + MetricNumber(value) + "\n";
  }
  return out;
}

void Metrics::RenderTasks(const std::vector<TaskSeries>& tasks, std::string* out) {
  if (tasks.empty()) return;
  auto series = [&](const char* name, const char* help, auto value) {
    *out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " gauge\n";
    for (const TaskSeries& t : tasks) {
      *out += std::string(name) + "{robot=\"" + LabelValue(t.robot) + "\",task=\"" +
              LabelValue(t.task) + "\"} " + MetricNumber(static_cast<double>(value(t))) + "\n";
    }
  };
  series("a3p_task_outcomes", "Outcomes of the task (the --metrics-tasks with the most).",
         [](const TaskSeries& t) { return t.outcomes; });
  series("a3p_task_entries", "Counted outcome modes of the task's table.",
         [](const TaskSeries& t) { return t.entries; });
}

std::string Metrics::BuildInfo(const std::string& version, const std::string& compiler) {
  return "# HELP a3p_build_info The build of this a3pd (always 1).\n"
         "# TYPE a3p_build_info gauge\n"
         "a3p_build_info{version=\"" +
         LabelValue(version) + "\",compiler=\"" + LabelValue(compiler) + "\"} 1\n";
}

std::string Metrics::LabelValue(const std::string& v) {
  std::string out;
  for (char c : v) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

}  // namespace a3p::server
