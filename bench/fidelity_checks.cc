#include "bench/fidelity_checks.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace a3p::bench {

using json = nlohmann::ordered_json;

Empirical EmpiricalOf(std::vector<double> xs) {
  std::sort(xs.begin(), xs.end());
  Empirical e;
  const auto n = static_cast<double>(xs.size());
  for (double x : xs) e.mean += x / n;
  auto quantile = [&](double p) {
    const auto i = static_cast<std::size_t>(std::max(0.0, std::ceil(p * n - 1e-9) - 1));
    return xs[std::min(i, xs.size() - 1)];
  };
  e.var05 = quantile(0.95);
  for (int k = 0; k < 4; ++k) {
    const double r = kRisks[k];
    if (r >= 1.0) {
      e.cvar[k] = e.mean;
      continue;
    }
    const double v = quantile(1 - r);
    double excess = 0;
    for (double x : xs) excess += std::max(0.0, x - v);
    e.cvar[k] = v + excess / (r * n);
  }
  return e;
}

core::Table Learn(const std::vector<double>& xs, std::vector<core::Event>* events) {
  core::Table table(core::Profile::kRobust);
  for (double x : xs) table.Apply({"step", "a", x, std::nullopt, true}, events);
  return table;
}

Answer AnswerOf(const core::Table& table) {
  Answer a;
  const core::TaskModel model = core::ModelFromTable(table).value();
  for (int k = 0; k < 4; ++k) a.at[k] = core::BestPolicy(model, model.start, kRisks[k]);
  for (const core::ModeInfo& m : table.Find("step", "a")->modes()) {
    a.confirmed_modes += m.tentative ? 0 : 1;
  }
  return a;
}

std::vector<double> Draw(const Shape& s, std::int64_t n, std::uint64_t seed) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a of the name: a stream per shape and seed
  for (char c : s.name) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  std::mt19937_64 rng(h ^ (seed * 0x9E3779B97F4A7C15ull));
  std::vector<double> xs(static_cast<std::size_t>(n));
  for (double& x : xs) x = s.sample(rng);
  return xs;
}

double Rel(double model, double reference) { return (model - reference) / std::fabs(reference); }

namespace {
bool Covers(const core::Interval& i, double x) { return i.lo <= x && x <= i.hi; }
}  // namespace

json CoverageChecks(const std::vector<Shape>& suite, int runs, int* failures) {
  json out = json::array();
  std::printf("\n95 %% intervals against the truth, %d seeded runs each (target 95 +- 3 %%)\n",
              runs);
  std::printf("%-16s %6s  %8s %10s %10s %8s\n", "shape", "N", "mean", "CVaR.2", "CVaR.05",
              "outlier");
  for (const Shape& s : suite) {
    if (s.name != "gaussian" && s.name != "lognormal-0.3" && s.name != "gamma-3" &&
        s.name != "failure-3%" && s.name != "uniform") {
      continue;
    }
    for (const std::int64_t n : {200, 2000}) {
      int mean = 0, cvar02 = 0, cvar005 = 0, outlier = 0;
      for (int run = 0; run < runs; ++run) {
        const Answer a =
            AnswerOf(Learn(Draw(s, n, 100000 + static_cast<std::uint64_t>(run)), nullptr));
        mean += Covers(a.at[0].intervals.expected_time, s.truth.mean);
        cvar02 += Covers(a.at[1].intervals.cvar, s.truth.cvar(0.2));
        cvar005 += Covers(a.at[2].intervals.cvar, s.truth.cvar(0.05));
        outlier += Covers(a.at[0].intervals.outlier_probability, s.failure_fraction);
      }
      auto frac = [&](int k) { return static_cast<double>(k) / runs; };
      // Checked: the mean and CVaR_0.2 everywhere, CVaR_0.05 from N = 2000 (100 tail samples),
      // the outlier probability of the failure shape. The rest is reported.
      std::string verdict;
      auto check = [&](const char* name, double c) {
        if (std::fabs(c - 0.95) > 0.03) verdict += std::string(" ") + name;
      };
      check("mean", frac(mean));
      check("CVaR.2", frac(cvar02));
      if (n >= 2000) check("CVaR.05", frac(cvar005));
      if (s.failure_fraction > 0) check("outlier", frac(outlier));
      // Fewer than 500 runs cannot resolve +-3 % (the binomial sd at 100 runs is 2.2 %): reported.
      if (runs < 500 && !verdict.empty()) verdict = " (not enough runs to check)";
      if (runs >= 500 && !verdict.empty()) ++*failures;
      std::printf("%-16s %6lld  %7.1f%% %9.1f%% %9.1f%% %7.1f%%  %s\n", s.name.c_str(),
                  static_cast<long long>(n), 100 * frac(mean), 100 * frac(cvar02),
                  100 * frac(cvar005), 100 * frac(outlier),
                  verdict.empty() ? "ok" : (runs < 500 ? verdict : "FAIL:" + verdict).c_str());
      out.push_back({{"shape", s.name},
                     {"n", n},
                     {"runs", runs},
                     {"mean", frac(mean)},
                     {"cvar_0.2", frac(cvar02)},
                     {"cvar_0.05", frac(cvar005)},
                     {"outlier_probability", frac(outlier)}});
    }
  }
  return out;
}

json DriftChecks(const std::vector<Shape>& suite, std::int64_t stationary, int* failures) {
  json out = json::object();
  // The drift case of docs/learning.md: a has 2000 samples of N(30, 2), b of N(35, 1); then a
  // becomes N(40, 2). The r = 1 decision is asked every 10 new samples of a; it must move to b
  // within 200 and stay.
  std::mt19937_64 rng(7);
  core::Table table(core::Profile::kRobust);
  std::vector<core::Event> events;
  for (int i = 0; i < 2000; ++i) {
    table.Apply({"step", "a", 30 + 2 * StdNormal(rng), std::nullopt, true});
    table.Apply({"step", "b", 35 + 1 * StdNormal(rng), std::nullopt, true});
  }
  int moved_at = -1;
  for (int i = 1; i <= 2000; ++i) {
    table.Apply({"step", "a", 40 + 2 * StdNormal(rng), std::nullopt, true}, &events);
    if (i % 10 != 0) continue;
    const core::TaskModel model = core::ModelFromTable(table).value();
    const core::DecisionResult d = core::Decide(model, model.Index("step"), 1.0);
    const bool on_b = model.states[static_cast<std::size_t>(model.Index("step"))]
                          .approaches[static_cast<std::size_t>(d.approach)]
                          .name == "b";
    if (on_b && moved_at < 0) moved_at = i;
    if (!on_b) moved_at = -1;
  }
  int drift_events = 0;
  for (const core::Event& e : events) drift_events += e.kind == core::EventKind::kDrift ? 1 : 0;
  const bool ok = moved_at > 0 && moved_at <= 200 && drift_events >= 1;
  if (!ok) ++*failures;
  std::printf(
      "\ndrift: N(30,2) -> N(40,2) against N(35,1): the r = 1 decision moved after %d new "
      "samples and stayed (target <= 200); %d drift event(s)  %s\n",
      moved_at, drift_events, ok ? "ok" : "FAIL");
  out["shift_moved_after"] = moved_at;
  out["shift_drift_events"] = drift_events;

  json quiet = json::array();
  int false_alarms = 0;
  for (const Shape& s : suite) {
    std::vector<core::Event> ev;
    const core::Table t = Learn(Draw(s, stationary, 424242), &ev);
    int alarms = 0;
    for (const core::Event& e : ev) alarms += e.kind == core::EventKind::kDrift ? 1 : 0;
    false_alarms += alarms;
    quiet.push_back({{"shape", s.name}, {"samples", stationary}, {"drift_events", alarms}});
    if (alarms > 0)
      std::printf("  %s: %d false drift event(s) in %lld stationary samples\n", s.name.c_str(),
                  alarms, static_cast<long long>(stationary));
  }
  if (false_alarms > 0) ++*failures;
  std::printf("stationary: %d drift event(s) in %lld samples of each of %zu shapes  %s\n",
              false_alarms, static_cast<long long>(stationary), suite.size(),
              false_alarms == 0 ? "ok" : "FAIL");
  out["stationary"] = std::move(quiet);
  return out;
}

}  // namespace a3p::bench
