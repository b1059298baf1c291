// Coverage of the 95 % intervals where the tail is thin: r in {0.01, 0.001, 1e-4} (1e-4 is what
// r = 0 means, core/risk.h) and N in {20, 50, 200, 2000}, on shapes whose tails are known in
// closed form: the Gaussian, Gaussian mixtures with a failure mode, and the corridor's whole task
// under the policy tuck / auto / auto (its 5 % shortcut error on the way). docs/learning.md
// ("How sure") shows the table this prints.
#include <cmath>
#include <cstdio>
#include <string>

#include "bench/experiment.h"
#include "bench/fidelity_checks.h"
#include "clients/sim/domain.h"
#include "clients/sim/sampler.h"
#include "core/risk.h"
#include "core/uncertainty.h"

namespace a3p::bench {
namespace {

using json = nlohmann::ordered_json;

constexpr double kThinRisks[] = {0.01, 0.001, 1e-4};
constexpr std::int64_t kThinNs[] = {20, 50, 200, 2000};

// Outside 95 +- 3 %: a stated limit down to 85 % (docs/learning.md lists each with its figure)
// or over-covering; below 85 % the check fails. Where the failure mode is missing from more than
// 5 % of the runs' samples, (1 - p)^N, no interval can hold the tail it did not see: reported
// with that share, not checked.
constexpr double kFloor = 0.85;
constexpr double kUnseenShare = 0.05;

bool Covers(const core::Interval& i, double x) { return i.lo <= x && x <= i.hi; }

struct Case {
  std::string name;
  // The learned model and the policy to judge, from N samples (or episodes) of seed `seed`.
  std::function<std::pair<core::TaskModel, core::Policy>(std::int64_t n, std::uint64_t seed)> learn;
  std::vector<core::Component> truth;  // the whole task's true duration mixture
  double failure = 0.0;                // the failure mode's mass on the way, 0 for none
};

Case OneStep(const Shape& s, std::vector<core::Component> mix) {
  return {s.name,
          [&s](std::int64_t n, std::uint64_t seed) {
            const core::TaskModel m = core::ModelFromTable(Learn(Draw(s, n, seed))).value();
            return std::pair{m, core::Policy{0}};
          },
          std::move(mix), s.failure_fraction};
}

Case Corridor(const sim::Domain& d) {
  const auto choice = [&d](int state) {
    const std::string& name = d.states[static_cast<std::size_t>(state)].name;
    return d.ApproachIndex(state, name == "START" ? "tuck" : "auto");
  };
  const core::TaskModel true_model = TrueModel(d);
  const auto policy_of = [choice, &d](const core::TaskModel& m) {
    core::Policy p(m.states.size(), -1);
    for (std::size_t s = 0; s < m.states.size(); ++s) {
      const int ds = d.Index(m.states[s].name);
      const std::string& want = d.states[static_cast<std::size_t>(ds)]
                                    .approaches[static_cast<std::size_t>(choice(ds))]
                                    .name;
      for (std::size_t a = 0; a < m.states[s].approaches.size(); ++a) {
        if (m.states[s].approaches[a].name == want) p[s] = static_cast<int>(a);
      }
    }
    return p;
  };
  const core::Policy true_policy = policy_of(true_model);
  return {"corridor",
          [&d, choice, policy_of](std::int64_t n, std::uint64_t seed) {
            sim::Sampler sampler(d, seed);
            core::Table table(core::Profile::kRobust);
            for (std::int64_t e = 0; e < n; ++e) {
              for (const sim::SimStep& st : sampler.Episode(choice)) {
                const sim::StateSpec& s = d.states[static_cast<std::size_t>(st.state)];
                std::optional<std::string> next;
                if (st.draw.next >= 0) next = d.states[static_cast<std::size_t>(st.draw.next)].name;
                table.Apply({s.name, s.approaches[static_cast<std::size_t>(st.approach)].name,
                             st.draw.duration, next, st.draw.next < 0});
              }
            }
            core::TaskModel m = core::ModelFromTable(table, "START").value();
            core::Policy p = policy_of(m);
            return std::pair{std::move(m), std::move(p)};
          },
          core::RemainingTime(true_model, true_policy, true_model.start).mixture, 0.05};
}

}  // namespace

json ThinTailChecks(const std::vector<Shape>& suite, int runs, int* failures) {
  static const sim::Domain corridor = *sim::LoadDomain(sim::BundledDomainPath("corridor"));
  std::vector<Case> cases;
  for (const Shape& s : suite) {
    if (s.name == "gaussian") cases.push_back(OneStep(s, {{1.0, 30, 2}}));
    if (s.name == "failure-3%")
      cases.push_back(OneStep(s, {{0.97, 30, 2, false}, {0.03, 90, 10, true}}));
    if (s.name == "failure-10%") {
      cases.push_back(OneStep(s, {{0.9, 300, 20, false}, {0.1, 900, 60, true}}));
    }
  }
  cases.push_back(Corridor(corridor));

  std::printf(
      "\nThin tails: 95 %% intervals of CVaR and VaR against the truth, %d seeded runs each\n"
      "(target 95 +- 3 %%; 'limit' between %.0f %% and 92 %%, stated in docs/learning.md)\n",
      runs, 100 * kFloor);
  std::printf("%-12s %6s", "shape", "N");
  for (double r : kThinRisks) std::printf("  CVaR %-6g VaR %-6g", r, r);
  std::printf("\n");
  json out = json::array();
  for (const Case& c : cases) {
    for (const std::int64_t n : kThinNs) {
      int cvar[3] = {}, var[3] = {}, extrapolated[3] = {};
      for (int run = 0; run < runs; ++run) {
        const auto [model, policy] = c.learn(n, 500000 + static_cast<std::uint64_t>(run));
        const core::Distribution dist = core::RemainingTime(model, policy, model.start);
        for (int k = 0; k < 3; ++k) {
          const double r = kThinRisks[k];
          const core::RiskFigures f = core::Figures(dist.mixture, r);
          const core::FigureIntervals i = core::Intervals(model, policy, model.start, dist, f, r);
          cvar[k] += Covers(i.cvar, core::Figures(c.truth, r).cvar);
          var[k] += Covers(i.var, core::MixtureQuantile(c.truth, 1 - r));
          extrapolated[k] += i.extrapolated;
        }
      }
      const auto frac = [&](int k) { return static_cast<double>(k) / runs; };
      const double unseen = std::pow(1.0 - c.failure, static_cast<double>(n));
      std::string verdict = "ok";
      json row = {{"shape", c.name}, {"n", n}, {"runs", runs}};
      std::printf("%-12s %6lld", c.name.c_str(), static_cast<long long>(n));
      for (int k = 0; k < 3; ++k) {
        for (const double got : {frac(cvar[k]), frac(var[k])}) {
          if (got < kFloor && runs >= 500) verdict = "FAIL";
          if (got < 0.92 && verdict == "ok") verdict = runs >= 500 ? "limit" : "(few runs)";
        }
        std::printf("  %10.1f%% %9.1f%%", 100 * frac(cvar[k]), 100 * frac(var[k]));
        char r[16];
        std::snprintf(r, sizeof r, "%g", kThinRisks[k]);
        row[std::string("cvar_") + r] = frac(cvar[k]);
        row[std::string("var_") + r] = frac(var[k]);
        row[std::string("extrapolated_") + r] = frac(extrapolated[k]);
      }
      if (c.failure > 0 && unseen > kUnseenShare) {
        char why[64];
        std::snprintf(why, sizeof why, "failure unseen in %.0f %%", 100 * unseen);
        verdict = why;
      }
      row["failure_unseen"] = unseen;
      if (verdict == "FAIL") ++*failures;
      std::printf("  %s\n", verdict.c_str());
      out.push_back(std::move(row));
    }
  }
  return out;
}

}  // namespace a3p::bench
