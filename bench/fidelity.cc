// bench/fidelity: how faithful the robust profile's answers are on realistic duration shapes.
//
// For every shape of bench/shapes.h, N in {20, 200, 2000, 20000} and several seeds, a one-step task
// learns N durations through core::Table (as the daemon does), then the risk engine answers at
// r = 1, 0.2, 0.05, 0.01. The answers are compared with the empirical figures of the same samples
// (so sampling noise cancels and only the model's error is left) and with the closed-form truth
// (for the 95 % intervals' coverage). Also: the drift scenario of docs/learning.md ("On real
// logs"), stationary runs for false drift alarms, and a figure of truth vs answered CVaR per shape.
//
// Writes results.json and fidelity.svg to --out; prints a table and the acceptance checks.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "a3p/command_line.h"
#include "bench/fidelity_checks.h"
#include "bench/fidelity_plot.h"

int main(int argc, char** argv) {
  using namespace a3p::bench;
  using json = nlohmann::ordered_json;
  CLI::App app("bench/fidelity: the robust profile's figures against the truth and the data");
  std::string out_dir = ".";
  int seeds = 5;
  int coverage_runs = 400;
  bool quick = false;
  app.add_option("--out", out_dir, "folder for results.json and fidelity.svg");
  app.add_option("--seeds", seeds, "seeds per shape and N")->check(CLI::Range(1, 1000));
  app.add_option("--coverage-runs", coverage_runs, "seeded runs per coverage check")
      ->check(CLI::Range(10, 100000));
  app.add_flag("--quick", quick, "N up to 2000, 2 seeds, 100 coverage runs");
  a3p::ParseOrExit(app, argc, argv);
  if (quick) {
    seeds = std::min(seeds, 2);
    coverage_runs = std::min(coverage_runs, 100);
  }
  const auto started = std::chrono::steady_clock::now();
  const std::vector<Shape> suite = Suite();
  std::vector<std::int64_t> sizes{20, 200, 2000, 20000};
  if (quick) sizes.pop_back();
  const FidelityLimits limits;

  json results = json::object();
  results["limits"] = {{"mean", limits.mean},
                       {"cvar_0.2", limits.cvar02},
                       {"cvar_0.05", limits.cvar005},
                       {"var_0.05", limits.var005},
                       {"cvar_0.01", limits.cvar001}};
  json runs = json::array();
  int failures = 0;
  std::vector<PlotPanel> panels;
  std::printf(
      "%-16s %6s  worst |model - empirical| / empirical over %d seeds      outlier p  modes\n",
      "shape", "N", seeds);
  std::printf("%-16s %6s  %7s %7s %7s %7s %7s   %9s  %5s\n", "", "", "mean", "VaR.05", "CVaR.2",
              "CVaR.05", "CVaR.01", "max", "max");
  for (const Shape& s : suite) {
    for (std::int64_t n : sizes) {
      double worst[5] = {};
      double worst_outlier = 0;
      double worst_failure_ratio = 1;  // max over runs with >= 3 failures of max(p/f, f/p)
      int most_modes = 0, fewest_modes = 1000;
      for (int seed = 1; seed <= seeds; ++seed) {
        const std::vector<double> xs = Draw(s, n, static_cast<std::uint64_t>(seed));
        const Empirical e = EmpiricalOf(xs);
        const Answer a = AnswerOf(Learn(xs, nullptr));
        const double errs[5] = {
            Rel(a.at[0].figures.expected_time, e.mean), Rel(a.at[2].figures.var, e.var05),
            Rel(a.at[1].figures.cvar, e.cvar[1]), Rel(a.at[2].figures.cvar, e.cvar[2]),
            Rel(a.at[3].figures.cvar, e.cvar[3])};
        for (int k = 0; k < 5; ++k) worst[k] = std::max(worst[k], std::fabs(errs[k]));
        const double op = a.at[0].figures.outlier_probability;
        worst_outlier = std::max(worst_outlier, op);
        if (s.failure_fraction > 0) {
          // docs/learning.md's target: within a factor 2 of the failure fraction once it occurred 3
          // times (the fraction of these samples: the designed one is what they were drawn from).
          const auto failed =
              std::count_if(xs.begin(), xs.end(), [&](double x) { return x > s.failure_above; });
          const double f = static_cast<double>(failed) / static_cast<double>(n);
          if (failed >= 3) {
            worst_failure_ratio =
                std::max(worst_failure_ratio, op > 0 ? std::max(op / f, f / op) : 1e9);
          }
        }
        most_modes = std::max(most_modes, a.confirmed_modes);
        fewest_modes = std::min(fewest_modes, a.confirmed_modes);
        runs.push_back({{"shape", s.name},
                        {"n", n},
                        {"seed", seed},
                        {"empirical",
                         {{"mean", e.mean},
                          {"var_0.05", e.var05},
                          {"cvar_0.2", e.cvar[1]},
                          {"cvar_0.05", e.cvar[2]},
                          {"cvar_0.01", e.cvar[3]}}},
                        {"model",
                         {{"mean", a.at[0].figures.expected_time},
                          {"var_0.05", a.at[2].figures.var},
                          {"cvar_0.2", a.at[1].figures.cvar},
                          {"cvar_0.05", a.at[2].figures.cvar},
                          {"cvar_0.01", a.at[3].figures.cvar},
                          {"outlier_probability", op},
                          {"confirmed_modes", a.confirmed_modes}}},
                        {"truth",
                         {{"mean", s.truth.mean},
                          {"var_0.05", s.truth.var05},
                          {"cvar_0.2", s.truth.cvar(0.2)},
                          {"cvar_0.05", s.truth.cvar(0.05)},
                          {"cvar_0.01", s.truth.cvar(0.01)}}}});
        if (n == 2000 && seed == 1) panels.push_back(PanelOf(s, Learn(xs, nullptr)));
      }
      // The targets of docs/learning.md ("On real logs"): errors for N >= 200 (CVaR_0.01 from N >=
      // 2000); outliers and modes.
      std::string verdict;
      if (n >= 200) {
        const double lim[5] = {limits.mean, limits.var005, limits.cvar02, limits.cvar005,
                               n >= 2000 ? limits.cvar001 : 1e9};
        const char* names[5] = {"mean", "VaR.05", "CVaR.2", "CVaR.05", "CVaR.01"};
        for (int k = 0; k < 5; ++k) {
          if (worst[k] > lim[k]) verdict += std::string(" ") + names[k];
        }
        if (s.failure_fraction == 0 && s.kind != "bimodal" && worst_outlier > 0.01)
          verdict += " outlier";
        if (s.failure_fraction > 0 && worst_failure_ratio > 2) verdict += " outlier";
        const int max_modes =
            s.kind == "skewed" || s.kind == "heavy" || s.kind == "bounded" ? 3 : s.true_modes;
        if (most_modes > max_modes) verdict += " modes";
        if ((s.kind == "gaussian" || s.kind == "rounded") && fewest_modes != 1) verdict += " modes";
        if (s.true_modes == 2 && s.failure_fraction * static_cast<double>(n) >= 30 &&
            fewest_modes != 2)
          verdict += " modes";
      }
      if (!verdict.empty()) ++failures;
      std::printf("%-16s %6lld  %6.2f%% %6.2f%% %6.2f%% %6.2f%% %6.2f%%   %9.4f  %2d-%-2d %s\n",
                  s.name.c_str(), static_cast<long long>(n), 100 * worst[0], 100 * worst[1],
                  100 * worst[2], 100 * worst[3], 100 * worst[4], worst_outlier, fewest_modes,
                  most_modes,
                  verdict.empty() ? (n >= 200 ? "ok" : "") : ("FAIL:" + verdict).c_str());
      std::fflush(stdout);
    }
  }
  results["runs"] = std::move(runs);
  results["coverage"] = CoverageChecks(suite, coverage_runs, &failures);
  results["thin_tails"] = ThinTailChecks(suite, coverage_runs, &failures);
  results["drift"] = DriftChecks(suite, quick ? 20000 : 100000, &failures);
  results["seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  results["failed_checks"] = failures;
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  std::ofstream json_out(out_dir + "/results.json");
  json_out << results.dump(1) << "\n";
  if (!json_out || !WritePlot(panels, out_dir + "/fidelity.svg")) {
    std::fprintf(stderr, "fidelity: cannot write into %s\n", out_dir.c_str());
    return 2;
  }
  std::printf("\nwrote %s/results.json and %s/fidelity.svg; %d check(s) failed; %.1f s\n",
              out_dir.c_str(), out_dir.c_str(), failures, results["seconds"].get<double>());
  return failures == 0 ? 0 : 1;
}
