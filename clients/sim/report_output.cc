#include "clients/sim/report_output.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "clients/sim/report_figures.h"

namespace a3p::sim {
namespace {

using nlohmann::ordered_json;

// The paper's Table II: (mse of probabilities as a fraction, mse of means, mse of sds).
struct PaperRow {
  const char* state;
  const char* approach;
  double prob, mean, sd;
};
constexpr PaperRow kPaperTable2[] = {
    {"NAV_PACKED", "auto", 0.00015, 0.94, 0.10}, {"NAV_PACKED", "shared", 0.00043, 3.85, 0.69},
    {"NAV_PACKED", "tele", 0.00027, 9.73, 2.20}, {"NAV_UNPACKED", "auto", 0.0, 0.01, 0.00},
    {"NAV_UNPACKED", "shared", 0.0, 0.06, 0.07}, {"NAV_UNPACKED", "tele", 0.00039, 7.87, 1.79},
};

double Quantile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double idx = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(idx));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (idx - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

ordered_json PooledJson(const PolicyRun& run, const std::map<std::string, int>& policies) {
  double sum = 0.0;
  for (double t : run.totals) sum += t;
  ordered_json j;
  ordered_json learned = ordered_json::array();
  for (const auto& [pol, count] : policies) {
    learned.push_back({{"policy", ordered_json::parse(pol)}, {"seeds", count}});
  }
  j["policies_learned"] = learned;
  j["episodes"] = run.totals.size();
  j["mean"] = sum / static_cast<double>(std::max<std::size_t>(run.totals.size(), 1));
  j["p50"] = Quantile(run.totals, 0.50);
  j["p95"] = Quantile(run.totals, 0.95);
  j["p99"] = Quantile(run.totals, 0.99);
  j["max"] = run.totals.empty() ? 0.0 : *std::max_element(run.totals.begin(), run.totals.end());
  j["outlier_rate"] = static_cast<double>(run.outlier_episodes) /
                      static_cast<double>(std::max<std::size_t>(run.totals.size(), 1));
  return j;
}

std::vector<PairError> Average(const std::vector<std::vector<PairError>>& per_seed) {
  std::vector<PairError> avg = per_seed.front();
  for (std::size_t i = 0; i < avg.size(); ++i) {
    avg[i].mse_prob = avg[i].mse_mean = avg[i].mse_sd = 0.0;
    for (const auto& seed : per_seed) {
      avg[i].mse_prob += seed[i].mse_prob;
      avg[i].mse_mean += seed[i].mse_mean;
      avg[i].mse_sd += seed[i].mse_sd;
    }
    const double n = static_cast<double>(per_seed.size());
    avg[i].mse_prob /= n;
    avg[i].mse_mean /= n;
    avg[i].mse_sd /= n;
  }
  return avg;
}

const PaperRow* PaperRowOf(const PairError& e) {
  for (const PaperRow& r : kPaperTable2) {
    if (e.state == r.state && e.approach == r.approach) return &r;
  }
  return nullptr;
}

ordered_json Table2Json(const std::vector<PairError>& rows, bool paper_rows_only) {
  ordered_json j = ordered_json::array();
  for (const PairError& e : rows) {
    if (paper_rows_only && PaperRowOf(e) == nullptr) continue;
    j.push_back({{"state", e.state},
                 {"approach", e.approach},
                 {"mse_prob", e.mse_prob},
                 {"mse_mean", e.mse_mean},
                 {"mse_sd", e.mse_sd}});
  }
  return j;
}

double Ratio(double a, double b) { return b > 0.0 ? a / b : (a == 0.0 ? 1.0 : INFINITY); }

void PrintTable2(const char* profile, const std::vector<PairError>& learned,
                 const std::vector<PairError>& oracle) {
  std::printf("\nTable II (%s): mean squared error over the seeds; paper | learned | oracle\n",
              profile);
  std::printf("  %-13s %-7s %-28s %-28s %-28s\n", "state", "approach", "prob (fraction)",
              "mean (s^2)", "sd (s^2)");
  for (std::size_t i = 0; i < learned.size(); ++i) {
    const PaperRow* p = PaperRowOf(learned[i]);
    auto cell = [](double paper, double l, double o, bool has_paper) {
      char buf[64];
      if (has_paper) {
        std::snprintf(buf, sizeof buf, "%.2g | %.2g | %.2g", paper, l, o);
      } else {
        std::snprintf(buf, sizeof buf, "- | %.2g | %.2g", l, o);
      }
      return std::string(buf);
    };
    std::printf("  %-13s %-7s %-28s %-28s %-28s\n", learned[i].state.c_str(),
                learned[i].approach.c_str(),
                cell(p ? p->prob : 0, learned[i].mse_prob, oracle[i].mse_prob, p).c_str(),
                cell(p ? p->mean : 0, learned[i].mse_mean, oracle[i].mse_mean, p).c_str(),
                cell(p ? p->sd : 0, learned[i].mse_sd, oracle[i].mse_sd, p).c_str());
  }
}

}  // namespace

bool WriteReport(const std::string& dir, const Domain& d,
                 const std::vector<ProfileReport>& profiles, double seconds,
                 const std::string& how) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    std::fprintf(stderr, "cannot create %s: %s\n", dir.c_str(), ec.message().c_str());
    return false;
  }
  ordered_json results;
  results["domain"] = d.name;
  results["how"] = how;
  results["true_entries"] = d.TrueEntries();
  ordered_json paper_table = ordered_json::array();
  for (const PaperRow& r : kPaperTable2) {
    paper_table.push_back({{"state", r.state},
                           {"approach", r.approach},
                           {"mse_prob", r.prob},
                           {"mse_mean", r.mean},
                           {"mse_sd", r.sd}});
  }
  results["paper"]["table2"] = paper_table;
  std::map<std::string, std::vector<std::vector<std::pair<std::int64_t, std::int64_t>>>> curves;
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> fig6;
  std::vector<std::vector<PairError>> oracle_all;
  std::size_t seeds = 0;
  for (const ProfileReport& pr : profiles) {
    seeds = pr.entries_final.size();
    ordered_json P;
    ordered_json converge = ordered_json::array();
    for (const auto& c : pr.converged_at) {
      if (c) {
        converge.push_back(*c);
      } else {
        converge.push_back(nullptr);
      }
    }
    const std::vector<PairError> avg = Average(pr.learned);
    const std::vector<PairError> avg_oracle = Average(pr.oracle);
    oracle_all.insert(oracle_all.end(), pr.oracle.begin(), pr.oracle.end());
    P["seeds"] = seeds;
    P["episodes"] = pr.episodes;
    P["entries_final"] = pr.entries_final;
    P["episodes_to_converge"] = converge;
    P["table2"] = Table2Json(avg, true);
    P["table2_all_pairs"] = Table2Json(avg, false);
    P["oracle_ratio"] = ordered_json::array();
    for (std::size_t i = 0; i < avg.size(); ++i) {
      if (PaperRowOf(avg[i]) == nullptr) continue;
      P["oracle_ratio"].push_back({{"state", avg[i].state},
                                   {"approach", avg[i].approach},
                                   {"mse_prob", Ratio(avg[i].mse_prob, avg_oracle[i].mse_prob)},
                                   {"mse_mean", Ratio(avg[i].mse_mean, avg_oracle[i].mse_mean)},
                                   {"mse_sd", Ratio(avg[i].mse_sd, avg_oracle[i].mse_sd)}});
    }
    P["policies"]["q_learning"] = PooledJson(pr.q_learning, pr.q_policies);
    P["policies"]["risk_averse"] = PooledJson(pr.risk_averse, pr.risk_policies);
    results["profiles"][pr.name] = P;
    curves[pr.name] = pr.curves;
    fig6[pr.name] = {pr.q_learning.totals, pr.risk_averse.totals};

    PrintTable2(pr.name.c_str(), avg, avg_oracle);
    std::printf("  entries at the end, per seed:");
    for (auto e : pr.entries_final) std::printf(" %lld", static_cast<long long>(e));
    std::printf(" (true: %d)\n  episodes to converge, per seed: %s\n", d.TrueEntries(),
                converge.dump().c_str());
    for (const char* which : {"q_learning", "risk_averse"}) {
      const auto& j = P["policies"][which];
      std::printf(
          "  %-12s mean %.1f  p50 %.1f  p95 %.1f  p99 %.1f  max %.1f  outliers %.2f%%  %s\n", which,
          j["mean"].get<double>(), j["p50"].get<double>(), j["p95"].get<double>(),
          j["p99"].get<double>(), j["max"].get<double>(), 100.0 * j["outlier_rate"].get<double>(),
          j["policies_learned"].empty() ? "" : j["policies_learned"][0]["policy"].dump().c_str());
    }
    std::fflush(stdout);
  }
  if (!oracle_all.empty()) results["oracle"]["table2"] = Table2Json(Average(oracle_all), true);

  // Figure data.
  {
    std::ofstream f(dir + "/fig5_entries.dat");
    f << "# episodes";
    for (const auto& [name, c] : curves)
      f << " " << name << "_mean " << name << "_min " << name << "_max";
    f << "\n";
    const std::size_t rows = curves.empty() ? 0 : curves.begin()->second.front().size();
    for (std::size_t i = 0; i < rows; ++i) {
      f << curves.begin()->second.front()[i].first;
      for (const auto& [name, c] : curves) {
        double sum = 0, lo = INFINITY, hi = -INFINITY;
        for (const auto& seed : c) {
          const auto v = static_cast<double>(seed[i].second);
          sum += v;
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
        f << " " << sum / static_cast<double>(c.size()) << " " << lo << " " << hi;
      }
      f << "\n";
    }
  }
  for (const auto& [name, runs] : fig6) {
    std::ofstream f(dir + "/fig6_" + name + ".dat");
    f << "# total_time_s q_learning_ccdf risk_averse_ccdf (fraction of episodes longer)\n";
    std::vector<double> q = runs.first, r = runs.second;
    std::sort(q.begin(), q.end());
    std::sort(r.begin(), r.end());
    const double hi = std::max(q.empty() ? 0 : q.back(), r.empty() ? 0 : r.back());
    for (double t = 0; t <= hi + 1; t += 1.0) {
      auto ccdf = [&](const std::vector<double>& v) {
        const auto above = v.end() - std::upper_bound(v.begin(), v.end(), t);
        return static_cast<double>(above) / static_cast<double>(std::max<std::size_t>(v.size(), 1));
      };
      f << t << " " << ccdf(q) << " " << ccdf(r) << "\n";
    }
  }
  std::vector<std::string> curve_names, fig6_names;
  for (const auto& [name, c] : curves) curve_names.push_back(name);
  for (const auto& [name, runs] : fig6) fig6_names.push_back(name);
  results["seconds"] = seconds;
  std::ofstream(dir + "/results.json") << results.dump(2) << "\n";

  PlotFigures(dir, d.TrueEntries(), seeds, curve_names, fig6_names);
  std::printf("\nwrote %s/results.json and figures (%.1f s)\n", dir.c_str(), seconds);
  return true;
}

}  // namespace a3p::sim
