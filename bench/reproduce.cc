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

#include "a3p/command_line.h"
#include "bench/experiment.h"
#include "clients/sim/report.h"
#include "clients/sim/report_output.h"

namespace {

struct Args {
  std::string out = "out/reproduction";
  int seeds = 10;
  std::int64_t episodes = 1000000;
  std::int64_t policy_episodes = 100000;
  std::vector<a3p::core::Profile> profiles{a3p::core::Profile::kPaper, a3p::core::Profile::kRobust};
  std::string domain = a3p::sim::BundledDomainPath("corridor");
};

Args Parse(int argc, char** argv) {
  Args a;
  std::string profile = "both";
  CLI::App app{"reproduce: the paper's corridor experiment in process (docs/reproduction.md)",
               "reproduce"};
  app.add_option("--out", a.out, "the results' folder")->capture_default_str();
  app.add_option("--seeds", a.seeds, "seeds per profile")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--episodes", a.episodes, "learning episodes per seed")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--policy-episodes", a.policy_episodes, "episodes each policy is run")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--profile", profile, "the learning profiles")
      ->check(CLI::IsMember({"paper", "robust", "both"}))
      ->capture_default_str();
  app.add_option("--domain", a.domain, "domain file (docs/domains.md)")->capture_default_str();
  a3p::ParseOrExit(app, argc, argv);
  if (profile != "both") a.profiles = {*a3p::core::ParseProfile(profile)};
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

}  // namespace

int main(int argc, char** argv) {
  const Args args = Parse(argc, argv);
  const auto domain = a3p::sim::LoadDomain(args.domain);
  if (!domain.ok()) {
    std::fprintf(stderr, "reproduce: %s\n", domain.status().ToString().c_str());
    return 1;
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::printf("Reproducing the paper's experiment on '%s': %d seeds x %lld episodes, profiles:",
              domain->name.c_str(), args.seeds, static_cast<long long>(args.episodes));
  for (auto p : args.profiles) std::printf(" %s", std::string(a3p::core::ProfileName(p)).c_str());
  std::printf("\n");
  std::fflush(stdout);

  std::vector<a3p::sim::ProfileReport> reports;
  for (const a3p::core::Profile profile : args.profiles) {
    a3p::sim::ProfileReport pr;
    pr.name = std::string(a3p::core::ProfileName(profile));
    pr.episodes = args.episodes;
    Progress progress(args.episodes);
    for (int seed = 1; seed <= args.seeds; ++seed) {
      const std::string label =
          pr.name + " seed " + std::to_string(seed) + "/" + std::to_string(args.seeds);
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
      pr.entries_final.push_back(r.entries_final);
      pr.converged_at.push_back(r.episodes_to_converge);
      pr.curves.push_back(r.entries);
      pr.learned.push_back(r.learned);
      pr.oracle.push_back(r.oracle);
      const auto qp = a3p::bench::QLearningPolicy(*domain, *r.table);
      const auto rp = a3p::bench::RiskPolicy(*domain, *r.table, 0.0);
      const std::uint64_t run_seed = 1000003ULL * static_cast<std::uint64_t>(seed);
      for (auto [policy, run, seen] : {std::tuple{&qp, &pr.q_learning, &pr.q_policies},
                                       std::tuple{&rp, &pr.risk_averse, &pr.risk_policies}}) {
        a3p::sim::PolicyRun one =
            a3p::sim::RunPolicy(*domain, *policy, args.policy_episodes, run_seed);
        run->totals.insert(run->totals.end(), one.totals.begin(), one.totals.end());
        run->outlier_episodes += one.outlier_episodes;
        ++(*seen)[a3p::sim::PolicyText(*domain, *policy)];
      }
    }
    reports.push_back(std::move(pr));
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return a3p::sim::WriteReport(args.out, *domain, reports, secs, "in process") ? 0 : 1;
}
