// reproduce: the paper's corridor experiment (Section IV), in process, for both learning profiles.
//
//   reproduce [--out DIR] [--seeds N] [--episodes N] [--profile paper|robust|both]
//             [--policy-episodes N] [--domain FILE]
//
// For each profile and seed it learns from `episodes` episodes (behaviour: greedy on Q with the
// exploration rule), recording the table's entries (Fig. 5); then it measures each learned pair
// against the truth and against the oracle (Table II), and runs Q-learning's greedy policy and
// A³P's risk-averse (r = 0) policy for `policy-episodes` episodes each (Fig. 6). It writes
// DIR/results.json, the figures' data and, when gnuplot is installed, DIR/fig5_entries.png and
// DIR/fig6_policies.png. docs/reproduction.md explains the figures.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench/experiment.h"

namespace {

using a3p::bench::PairError;
using nlohmann::ordered_json;

struct Args {
  std::string out = "out/reproduction";
  int seeds = 10;
  std::int64_t episodes = 1000000;
  std::int64_t policy_episodes = 100000;
  std::vector<a3p::core::Profile> profiles{a3p::core::Profile::kPaper, a3p::core::Profile::kRobust};
  std::string domain = a3p::sim::BundledDomainPath("corridor");
};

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

[[noreturn]] void Usage(const char* why) {
  std::fprintf(stderr,
               "reproduce: %s\nusage: reproduce [--out DIR] [--seeds N] [--episodes N] "
               "[--profile paper|robust|both] [--policy-episodes N] [--domain FILE]\n",
               why);
  std::exit(2);
}

std::int64_t PositiveInt(const char* flag, const char* v) {
  char* end = nullptr;
  const long long x = std::strtoll(v, &end, 10);
  if (end == v || *end != '\0' || x <= 0)
    Usage((std::string(flag) + " needs a positive integer").c_str());
  return x;
}

Args Parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string f = argv[i];
    if (f == "--help" || f == "-h") {
      std::printf(
          "usage: reproduce [--out DIR] [--seeds N] [--episodes N] [--profile "
          "paper|robust|both] [--policy-episodes N] [--domain FILE]\n");
      std::exit(0);
    }
    if (i + 1 >= argc) Usage((f + " needs a value").c_str());
    const char* v = argv[++i];
    if (f == "--out") {
      a.out = v;
    } else if (f == "--seeds") {
      a.seeds = static_cast<int>(PositiveInt("--seeds", v));
    } else if (f == "--episodes") {
      a.episodes = PositiveInt("--episodes", v);
    } else if (f == "--policy-episodes") {
      a.policy_episodes = PositiveInt("--policy-episodes", v);
    } else if (f == "--domain") {
      a.domain = v;
    } else if (f == "--profile") {
      const std::string p = v;
      if (p == "both") continue;
      const auto parsed = a3p::core::ParseProfile(p);
      if (!parsed) Usage("--profile is paper, robust or both");
      a.profiles = {*parsed};
    } else {
      Usage(("unknown flag " + f).c_str());
    }
  }
  return a;
}

class Progress {
 public:
  explicit Progress(std::int64_t total) : total_(total), tty_(isatty(STDERR_FILENO) != 0) {}
  void Show(const std::string& what, std::int64_t done) {
    const int pct = static_cast<int>(100 * done / std::max<std::int64_t>(total_, 1));
    if (tty_) {
      std::fprintf(stderr, "\r  %-40s %3d%%", what.c_str(), pct);
      if (done >= total_) std::fputc('\n', stderr);
    } else if (pct >= next_pct_) {
      std::fprintf(stderr, "  %s %d%%\n", what.c_str(), pct);
      next_pct_ = pct + 25;
    }
  }
  void Reset() { next_pct_ = 0; }

 private:
  std::int64_t total_;
  bool tty_;
  int next_pct_ = 0;
};

double Quantile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double idx = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(idx));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (idx - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

ordered_json PolicyJson(const a3p::sim::Domain& d, const a3p::bench::DomainPolicy& p) {
  ordered_json j = ordered_json::object();
  // Only the states the policy visits from the start.
  int s = d.start;
  std::vector<char> seen(d.states.size(), 0);
  std::vector<int> queue{s};
  for (std::size_t i = 0; i < queue.size(); ++i) {
    const auto& st = d.states[static_cast<std::size_t>(queue[i])];
    if (!st.learning()) continue;
    const auto& a = st.approaches[static_cast<std::size_t>(p[static_cast<std::size_t>(queue[i])])];
    j[st.name] = a.name;
    for (const auto& t : a.next) {
      if (t.state >= 0 && !seen[static_cast<std::size_t>(t.state)]) {
        seen[static_cast<std::size_t>(t.state)] = 1;
        queue.push_back(t.state);
      }
    }
  }
  return j;
}

struct Pooled {
  std::vector<double> totals;
  std::int64_t outliers = 0;
  std::map<std::string, int> policies;  // policy json -> seeds that learned it
};

ordered_json PooledJson(const Pooled& p) {
  double sum = 0.0;
  for (double t : p.totals) sum += t;
  ordered_json j;
  ordered_json learned = ordered_json::array();
  for (const auto& [pol, count] : p.policies) {
    learned.push_back({{"policy", ordered_json::parse(pol)}, {"seeds", count}});
  }
  j["policies_learned"] = learned;
  j["episodes"] = p.totals.size();
  j["mean"] = sum / static_cast<double>(std::max<std::size_t>(p.totals.size(), 1));
  j["p50"] = Quantile(p.totals, 0.50);
  j["p95"] = Quantile(p.totals, 0.95);
  j["p99"] = Quantile(p.totals, 0.99);
  j["max"] = p.totals.empty() ? 0.0 : *std::max_element(p.totals.begin(), p.totals.end());
  j["outlier_rate"] = static_cast<double>(p.outliers) /
                      static_cast<double>(std::max<std::size_t>(p.totals.size(), 1));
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

bool HaveGnuplot() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

}  // namespace

int main(int argc, char** argv) {
  const Args args = Parse(argc, argv);
  const auto domain = a3p::sim::LoadDomain(args.domain);
  if (!domain.ok()) {
    std::fprintf(stderr, "reproduce: %s\n", domain.status().ToString().c_str());
    return 1;
  }
  std::error_code ec;
  std::filesystem::create_directories(args.out, ec);
  if (ec) {
    std::fprintf(stderr, "reproduce: cannot create %s: %s\n", args.out.c_str(),
                 ec.message().c_str());
    return 1;
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::printf("Reproducing the paper's experiment on '%s': %d seeds x %lld episodes, profiles:",
              domain->name.c_str(), args.seeds, static_cast<long long>(args.episodes));
  for (auto p : args.profiles) std::printf(" %s", std::string(a3p::core::ProfileName(p)).c_str());
  std::printf("\n");
  std::fflush(stdout);

  ordered_json results;
  results["domain"] = domain->name;
  results["true_entries"] = domain->TrueEntries();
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

  for (const a3p::core::Profile profile : args.profiles) {
    const std::string name(a3p::core::ProfileName(profile));
    ordered_json P;
    std::vector<std::int64_t> entries_final, converge;
    ordered_json converge_json = ordered_json::array();
    std::vector<std::vector<PairError>> learned, oracle;
    Pooled q_pool, r_pool;
    Progress progress(args.episodes);
    for (int seed = 1; seed <= args.seeds; ++seed) {
      const std::string label =
          name + " seed " + std::to_string(seed) + "/" + std::to_string(args.seeds);
      progress.Reset();
      a3p::bench::ExperimentOptions o;
      o.profile = profile;
      o.seed = static_cast<std::uint64_t>(seed);
      o.episodes = args.episodes;
      o.progress = [&](std::int64_t done) {
        if (done % std::max<std::int64_t>(args.episodes / 100, 10000) == 0)
          progress.Show(label, done);
      };
      a3p::bench::ExperimentResult r = a3p::bench::RunExperiment(*domain, o);
      progress.Show(label, args.episodes);
      entries_final.push_back(r.entries_final);
      if (r.episodes_to_converge) {
        converge_json.push_back(*r.episodes_to_converge);
      } else {
        converge_json.push_back(nullptr);
      }
      curves[name].push_back(r.entries);
      learned.push_back(r.learned);
      oracle.push_back(r.oracle);
      oracle_all.push_back(r.oracle);

      const auto qp = a3p::bench::QLearningPolicy(*domain, *r.table);
      const auto rp = a3p::bench::RiskPolicy(*domain, *r.table, 0.0);
      const std::uint64_t run_seed = 1000003ULL * static_cast<std::uint64_t>(seed);
      auto qrun = a3p::bench::RunPolicy(*domain, qp, args.policy_episodes, run_seed);
      auto rrun = a3p::bench::RunPolicy(*domain, rp, args.policy_episodes, run_seed);
      q_pool.totals.insert(q_pool.totals.end(), qrun.totals.begin(), qrun.totals.end());
      q_pool.outliers += qrun.outlier_episodes;
      ++q_pool.policies[PolicyJson(*domain, qp).dump()];
      r_pool.totals.insert(r_pool.totals.end(), rrun.totals.begin(), rrun.totals.end());
      r_pool.outliers += rrun.outlier_episodes;
      ++r_pool.policies[PolicyJson(*domain, rp).dump()];
    }
    const std::vector<PairError> avg = Average(learned);
    const std::vector<PairError> avg_oracle = Average(oracle);
    P["seeds"] = args.seeds;
    P["episodes"] = args.episodes;
    P["entries_final"] = entries_final;
    P["episodes_to_converge"] = converge_json;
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
    P["policies"]["q_learning"] = PooledJson(q_pool);
    P["policies"]["risk_averse"] = PooledJson(r_pool);
    results["profiles"][name] = P;
    fig6[name] = {q_pool.totals, r_pool.totals};

    PrintTable2(name.c_str(), avg, avg_oracle);
    std::printf("  entries at the end, per seed:");
    for (auto e : entries_final) std::printf(" %lld", static_cast<long long>(e));
    std::printf(" (true: %d)\n  episodes to converge, per seed: %s\n", domain->TrueEntries(),
                converge_json.dump().c_str());
    for (const char* which : {"q_learning", "risk_averse"}) {
      const auto& j = P["policies"][which];
      std::printf(
          "  %-12s mean %.1f  p50 %.1f  p95 %.1f  p99 %.1f  max %.1f  outliers %.2f%%  %s\n", which,
          j["mean"].get<double>(), j["p50"].get<double>(), j["p95"].get<double>(),
          j["p99"].get<double>(), j["max"].get<double>(), 100.0 * j["outlier_rate"].get<double>(),
          j["policies_learned"][0]["policy"].dump().c_str());
    }
    std::fflush(stdout);
  }
  if (!oracle_all.empty()) results["oracle"]["table2"] = Table2Json(Average(oracle_all), true);

  // Figure data.
  {
    std::ofstream f(args.out + "/fig5_entries.dat");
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
    std::ofstream f(args.out + "/fig6_" + name + ".dat");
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
  results["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ofstream(args.out + "/results.json") << results.dump(2) << "\n";

  if (HaveGnuplot()) {
    std::ofstream g(args.out + "/figures.gp");
    g << "set terminal pngcairo size 900,560 font 'sans,11'\n"
         "set output '"
      << args.out
      << "/fig5_entries.png'\n"
         "set title 'Fig. 5: table entries against episodes (mean, min-max over "
      << args.seeds
      << " seeds)'\nset xlabel 'episodes'\nset ylabel 'entries'\nset logscale x\nset key top left\n"
         "set grid\nset yrange [0:*]\n";
    g << "plot " << domain->TrueEntries() << " title 'true entries' lw 2 dt 2 lc 'black'";
    int col = 2;
    for (const auto& [name, c] : curves) {
      const char* colour = name == "paper" ? "#d95f02" : "#1b6ac9";
      g << ", '" << args.out << "/fig5_entries.dat' using 1:" << col + 1 << ":" << col + 2
        << " with filledcurves fs transparent solid 0.25 lc '" << colour << "' title '" << name
        << " min-max', '' using 1:" << col << " with lines lw 2 lc '" << colour << "' title '"
        << name << " mean'";
      col += 3;
    }
    g << "\nunset logscale x\nset logscale y\nset format y '10^{%T}'\nset yrange [1e-6:1.5]\n"
         "set key top right\n";
    for (const auto& [name, runs] : fig6) {
      g << "set output '" << args.out << "/fig6_policies" << (fig6.size() > 1 ? "_" + name : "")
        << ".png'\nset title 'Fig. 6 (" << name
        << "): P(total time > t), Q-learning policy vs A3P risk-averse (r = 0)'\n"
           "set xlabel 't (s)'\nset ylabel 'fraction of episodes longer than t'\n"
           "plot '"
        << args.out << "/fig6_" << name
        << ".dat' using 1:2 with lines lw 2 title 'Q-learning (risk-neutral)', '' using 1:3 with "
           "lines lw 2 title 'A3P r = 0 (risk-averse)'\n";
    }
    g.close();
    if (std::system(("gnuplot '" + args.out + "/figures.gp'").c_str()) != 0) {
      std::fprintf(stderr, "reproduce: gnuplot failed; the figures' data are in %s\n",
                   args.out.c_str());
    }
  } else {
    std::fprintf(stderr, "reproduce: gnuplot not found; figure data written, no images\n");
  }
  std::printf("\nwrote %s/results.json and figures (%.1f s)\n", args.out.c_str(),
              results["seconds"].get<double>());
  return 0;
}
