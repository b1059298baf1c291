// a3p-corridor: the corridor simulator, a client of a3pd over HTTP (docs/contract.md §7).
//
//   a3p-corridor [--server URL] [--robot ID] [--task ID] [--episodes N] [--seed S]
//                [--domain FILE] [--robots N] [--quiet]
//   a3p-corridor --reproduce --out DIR [--seeds N] [--episodes N] [--profile paper|robust|both]
//                [--policy-episodes N] [--server URL] [--domain FILE]
//
// Each simulated robot runs the domain's task as a TaskMachine: its approaches draw their
// durations from the domain (so the time reported is simulated, not waited for), and every
// learning state asks the daemon which approach to take with the paper's behaviour (greedy on
// Q-learning, with the exploration rule; the rule's uniforms come from the seed, so a run is
// reproducible and, for one robot, learns the same table as bench/reproduce in process). With
// --robots N the fleet runs in parallel, robot i as ID-i. At the end it prints what the first
// robot's table learned: entries, the policies at r = 1 and r = 0, and the risk curve.
//
// --reproduce runs the paper's experiment end to end over HTTP: per profile and seed, a fresh task
// (robot "reproduce", task PROFILE-seedS, its profile set by a definition) learns from the
// episodes, its entries are read at the checkpoints, its table is measured against the truth and
// the oracle, and its two policies are run; the same results.json and figures as bench/reproduce
// are written to DIR, through the same report code. With the same seeds and episodes they agree.
#include <unistd.h>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "a3p/client.h"
#include "a3p/command_line.h"
#include "a3p/task_machine.h"
#include "clients/sim/domain.h"
#include "clients/sim/report.h"
#include "clients/sim/report_output.h"
#include "clients/sim/sampler.h"
#include "clients/tools/client_flags.h"
#include "clients/tools/print_table.h"

namespace {

using namespace a3p;

[[noreturn]] void Usage(const std::string& why) {
  std::fprintf(stderr, "a3p-corridor: %s (see --help)\n", why.c_str());
  std::exit(kUsageExit);
}

// What a simulated step drew: the approach's index (-1 for a plain state) and the draw.
using StepObserver = std::function<void(int state, int approach, const sim::Draw& draw)>;

// The machine of one simulated robot over `domain`: its approaches draw their durations from
// `sampler`; `observe` (optional) sees every draw, in order.
client::TaskMachine BuildMachine(client::Client* c, const std::string& robot,
                                 const std::string& task, const sim::Domain& d,
                                 sim::Sampler* sampler, StepObserver observe = {}) {
  client::TaskMachine m(c, robot, task);
  std::map<std::string, std::string> transitions{{"$end", ""}};
  for (const sim::StateSpec& other : d.states) transitions[other.name] = other.name;
  auto label = [&d](int next) {
    return next < 0 ? std::string("$end") : d.states[static_cast<std::size_t>(next)].name;
  };
  for (std::size_t s = 0; s < d.states.size(); ++s) {
    const sim::StateSpec& spec = d.states[s];
    const int si = static_cast<int>(s);
    if (spec.learning()) {
      std::vector<std::pair<std::string, client::Action>> approaches;
      for (std::size_t a = 0; a < spec.approaches.size(); ++a) {
        const int ai = static_cast<int>(a);
        approaches.emplace_back(spec.approaches[a].name, [sampler, si, ai, label, observe] {
          const sim::Draw draw = sampler->DrawApproach(si, ai);
          if (observe) observe(si, ai, draw);
          return client::StepResult{label(draw.next), draw.duration};
        });
      }
      m.AddLearningState(spec.name, std::move(approaches), transitions);
    } else {
      m.AddPlainState(
          spec.name,
          [sampler, si, label, observe] {
            const sim::Draw draw = sampler->DrawPlain(si);
            if (observe) observe(si, -1, draw);
            return client::StepResult{label(draw.next), draw.duration};
          },
          transitions);
    }
  }
  m.SetStart(d.states[static_cast<std::size_t>(d.start)].name);
  return m;
}

std::string PolicyLine(const std::map<std::string, std::string>& p, const sim::Domain& d) {
  // In task order from the start: state -> approach -> next...
  std::string out;
  int s = d.start;
  for (int guard = 0; s >= 0 && guard < 64; ++guard) {
    const auto& spec = d.states[static_cast<std::size_t>(s)];
    const auto it = p.find(spec.name);
    if (it == p.end()) break;
    out += (out.empty() ? "" : " -> ") + spec.name + ":" + it->second;
    const int a = d.ApproachIndex(s, it->second);
    if (a < 0) break;
    const auto& next = spec.approaches[static_cast<std::size_t>(a)].next;
    s = next.empty() ? -1 : next.front().state;
  }
  return out;
}

struct Reproduction {
  std::string out;
  int seeds = 10;
  long episodes = 20000;
  long policy_episodes = 20000;
  std::vector<std::string> profiles{"paper", "robust"};
};

// The greedy-on-Q policy of a table read over HTTP (an approach never tried has Q = 0).
sim::DomainPolicy QPolicy(const sim::Domain& d, const client::TableView& t) {
  sim::DomainPolicy p(d.states.size(), -1);
  for (std::size_t s = 0; s < d.states.size(); ++s) {
    if (!d.states[s].learning()) continue;
    double best = 0.0;
    for (std::size_t a = 0; a < d.states[s].approaches.size(); ++a) {
      const client::PairView* pair = t.Find(d.states[s].name, d.states[s].approaches[a].name);
      const double q = pair == nullptr ? 0.0 : pair->q;
      if (a == 0 || q < best) {
        best = q;
        p[s] = static_cast<int>(a);
      }
    }
  }
  return p;
}

int Reproduce(client::Client& c, const sim::Domain& d, const Reproduction& rep) {
  const auto t0 = std::chrono::steady_clock::now();
  std::printf("Reproducing the paper's experiment over HTTP on '%s': %d seeds x %ld episodes\n",
              d.name.c_str(), rep.seeds, rep.episodes);
  std::vector<sim::ProfileReport> reports;
  for (const std::string& profile : rep.profiles) {
    sim::ProfileReport pr;
    pr.name = profile;
    pr.episodes = rep.episodes;
    for (int seed = 1; seed <= rep.seeds; ++seed) {
      const std::string robot = "reproduce", task = profile + "-seed" + std::to_string(seed);
      // A fresh task with the profile under test.
      if (Status s = c.DeleteTask(robot, task); !s.ok() && s.code() != StatusCode::kNotFound) {
        std::fprintf(stderr, "a3p-corridor: %s\n", s.ToString().c_str());
        return 1;
      }
      if (Status s = c.PutDefinition(robot, task, "{\"profile\":\"" + profile + "\"}"); !s.ok()) {
        std::fprintf(stderr, "a3p-corridor: %s\n", s.ToString().c_str());
        return 1;
      }
      sim::Sampler sampler(d, static_cast<std::uint64_t>(seed));
      sim::Rng choice(static_cast<std::uint64_t>(seed) ^ 0xa3a3a3a3a3a3a3a3ULL);
      sim::Oracle oracle;
      struct Pending {
        int state = -1, approach = -1, mode = -1;
        double duration = 0.0;
      } pending;
      auto flush = [&] {
        if (pending.state >= 0)
          oracle.Add(pending.state, pending.approach, pending.mode, pending.duration);
        pending = Pending{};
      };
      client::TaskMachine m =
          BuildMachine(&c, robot, task, d, &sampler, [&](int s, int a, const sim::Draw& draw) {
            if (a < 0) {
              if (pending.state >= 0)
                pending.duration += draw.duration;  // a plain state's delayed reward
              return;
            }
            flush();
            pending = {s, a, draw.mode, draw.duration};
          });
      client::RunOptions o;
      o.explore = true;  // learning: the paper's exploration
      o.greedy_q = true;
      o.uniforms = [&choice] {
        const double u1 = choice.Uniform();
        return std::make_pair(u1, choice.Uniform());
      };
      std::vector<std::pair<std::int64_t, std::int64_t>> curve;
      std::int64_t converged_from = -1;
      for (long e = 1; e <= rep.episodes; ++e) {
        StatusOr<client::Trace> t = m.Run(o);
        flush();
        if (!t.ok() || m.queued() > 0) {
          std::fprintf(stderr, "a3p-corridor: the daemon went away during the reproduction\n");
          return 1;
        }
        if (sim::IsCheckpoint(e)) {
          StatusOr<client::TableView> table = c.Table(robot, task);
          if (!table.ok()) return 1;
          curve.emplace_back(e, table->entries);
          if (table->entries == d.TrueEntries()) {
            if (converged_from < 0) converged_from = e;
          } else {
            converged_from = -1;
          }
        }
        if (e % std::max<long>(1, rep.episodes / 4) == 0) {
          std::fprintf(stderr, "  %s seed %d/%d %ld%%\n", profile.c_str(), seed, rep.seeds,
                       100 * e / rep.episodes);
        }
      }
      StatusOr<client::TableView> table = c.Table(robot, task);
      if (!table.ok()) return 1;
      pr.entries_final.push_back(table->entries);
      pr.converged_at.push_back(converged_from >= 0 ? std::optional<std::int64_t>(converged_from)
                                                    : std::nullopt);
      pr.curves.push_back(std::move(curve));
      std::vector<sim::PairError> learned;
      for (const sim::StateSpec& s : d.states) {
        for (const sim::ApproachSpec& a : s.approaches) {
          std::vector<sim::ModeEstimate> est;
          if (const client::PairView* p = table->Find(s.name, a.name)) {
            for (const client::Mode& mo : p->modes) {
              if (!mo.tentative) est.push_back({mo.mean, mo.sd, mo.probability});
            }
          }
          learned.push_back(sim::ErrorsOf(s, a, est));
        }
      }
      pr.learned.push_back(std::move(learned));
      pr.oracle.push_back(oracle.Errors(d));
      const sim::DomainPolicy qp = QPolicy(d, *table);
      sim::DomainPolicy risk_policy = qp;  // for states the risk policy never reaches
      if (StatusOr<client::PolicyAnswer> p = c.Policy(robot, task, 0.0); p.ok()) {
        for (const auto& [state, approach] : p->policy) {
          const int s = d.Index(state);
          if (s >= 0) risk_policy[static_cast<std::size_t>(s)] = d.ApproachIndex(s, approach);
        }
      }
      const sim::DomainPolicy& rp = risk_policy;
      const std::uint64_t run_seed = 1000003ULL * static_cast<std::uint64_t>(seed);
      for (auto [policy, run, seen] : {std::tuple{&qp, &pr.q_learning, &pr.q_policies},
                                       std::tuple{&rp, &pr.risk_averse, &pr.risk_policies}}) {
        sim::PolicyRun one = sim::RunPolicy(d, *policy, rep.policy_episodes, run_seed);
        run->totals.insert(run->totals.end(), one.totals.begin(), one.totals.end());
        run->outlier_episodes += one.outlier_episodes;
        ++(*seen)[sim::PolicyText(d, *policy)];
      }
    }
    reports.push_back(std::move(pr));
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sim::WriteReport(rep.out, d, reports, secs, "over HTTP") ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  std::string robot = "pr2", task = "corridor", domain_path = sim::BundledDomainPath("corridor");
  long episodes = 2000, robots = 1;
  std::uint64_t seed = 1;
  bool quiet = false;
  bool reproduce = false;
  Reproduction rep;
  std::string profile = "both";
  CLI::App app{"a3p-corridor: the corridor simulator, a client of a3pd over HTTP", "a3p-corridor"};
  tools::ClientFlags flags;
  tools::AddClientFlags(app, &flags);
  app.add_option("--robot", robot, "robot id (with --robots N: ID-1 ... ID-N)")
      ->capture_default_str();
  app.add_option("--task", task, "task id")->capture_default_str();
  CLI::Option* episodes_opt =
      app.add_option("--episodes", episodes,
                     "episodes per robot (with --reproduce: per seed, default " +
                         std::to_string(rep.episodes) + ")")
          ->check(a3p::Positive())
          ->capture_default_str();
  app.add_option("--seed", seed, "the exploration and sampling seed")
      ->check(a3p::Positive())
      ->capture_default_str();
  app.add_option("--domain", domain_path, "domain file (docs/domains.md)")->capture_default_str();
  app.add_option("--robots", robots, "robots run in parallel")
      ->check(a3p::Positive())
      ->capture_default_str();
  app.add_flag("--quiet", quiet, "print no progress and no table");
  app.add_flag("--reproduce", reproduce, "run the paper's experiment over HTTP into --out DIR");
  app.add_option("--out", rep.out, "--reproduce: the results' folder");
  app.add_option("--seeds", rep.seeds, "--reproduce: seeds per profile")
      ->check(a3p::Positive())
      ->capture_default_str();
  app.add_option("--policy-episodes", rep.policy_episodes,
                 "--reproduce: episodes each policy is run")
      ->check(a3p::Positive())
      ->capture_default_str();
  app.add_option("--profile", profile, "--reproduce: the learning profiles")
      ->check(CLI::IsMember({"paper", "robust", "both"}))
      ->capture_default_str();
  ParseOrExit(app, argc, argv);
  if (profile != "both") rep.profiles = {profile};
  const bool episodes_given = episodes_opt->count() > 0;
  const StatusOr<sim::Domain> domain = sim::LoadDomain(domain_path);
  if (!domain.ok()) {
    std::fprintf(stderr, "a3p-corridor: %s\n", domain.status().ToString().c_str());
    return 1;
  }
  const client::ClientOptions options = flags.Resolved();
  client::Client c(options);
  if (Status s = c.Health(); !s.ok()) {
    std::fprintf(stderr, "a3p-corridor: no daemon at %s: %s\n", options.server.c_str(),
                 s.ToString().c_str());
    return 1;
  }
  if (reproduce) {
    if (rep.out.empty()) Usage("--reproduce needs --out DIR");
    if (episodes_given) rep.episodes = episodes;
    return Reproduce(c, *domain, rep);
  }
  const bool tty = isatty(STDERR_FILENO) != 0;
  std::atomic<long> done{0};
  std::atomic<long> fallbacks{0};
  std::vector<std::thread> fleet;
  for (long r = 0; r < robots; ++r) {
    fleet.emplace_back([&, r] {
      const std::string id = robots == 1 ? robot : robot + "-" + std::to_string(r + 1);
      const std::uint64_t s = seed + static_cast<std::uint64_t>(r);
      sim::Sampler sampler(*domain, s);
      sim::Rng choice(s ^ 0xa3a3a3a3a3a3a3a3ULL);  // the same streams as bench/reproduce
      client::TaskMachine m = BuildMachine(&c, id, task, *domain, &sampler);
      client::RunOptions o;
      o.explore = true;  // learning: the paper's exploration
      o.greedy_q = true;
      o.uniforms = [&choice] {
        const double u1 = choice.Uniform();
        return std::make_pair(u1, choice.Uniform());
      };
      for (long e = 0; e < episodes; ++e) {
        StatusOr<client::Trace> t = m.Run(o);
        if (!t.ok()) {
          std::fprintf(stderr, "a3p-corridor: %s\n", t.status().ToString().c_str());
          std::exit(1);
        }
        for (const auto& st : t->steps) fallbacks += st.fallback ? 1 : 0;
        const long n = ++done;
        const long total = episodes * robots;
        if (!quiet && (n % std::max<long>(1, total / 20) == 0 || n == total)) {
          std::fprintf(stderr,
                       tty ? "\r  simulating: %ld/%ld episodes (%3ld%%)"
                           : "  simulating: %ld/%ld episodes (%ld%%)\n",
                       n, total, 100 * n / total);
        }
      }
      (void)m.Flush();
    });
  }
  for (auto& t : fleet) t.join();
  if (!quiet && tty) std::fputc('\n', stderr);
  const std::string first = robots == 1 ? robot : robot + "-1";
  StatusOr<client::TableView> table = c.Table(first, task);
  if (!table.ok()) {
    std::fprintf(stderr, "a3p-corridor: %s\n", table.status().ToString().c_str());
    return 1;
  }
  std::printf("\n%s/%s: %lld outcomes, %lld entries (the domain has %d)%s\n", first.c_str(),
              task.c_str(), static_cast<long long>(table->outcomes),
              static_cast<long long>(table->entries), domain->TrueEntries(),
              fallbacks > 0 ? " - some steps ran without the daemon" : "");
  tools::PrintTable(*table);
  for (double r : {1.0, 0.0}) {
    StatusOr<client::PolicyAnswer> p = c.Policy(first, task, r);
    if (!p.ok()) continue;
    const client::Figures& f = p->figures;
    std::printf("policy at r = %g: %s   expected %.1f s, CVaR %.1f s", r,
                PolicyLine(p->policy, *domain).c_str(), f.expected_time, f.cvar);
    if (f.cvar_interval) {
      std::printf(" (95 %%: %.1f-%.1f)", f.cvar_interval->lo, f.cvar_interval->hi);
    }
    std::printf(", outlier probability %.3f%s\n", f.outlier_probability,
                f.extrapolated ? " - CVaR extrapolated beyond the longest seen" : "");
  }
  StatusOr<client::RiskCurveAnswer> curve = c.RiskCurve(first, task, 21);
  if (curve.ok()) {
    std::printf("risk curve (21 points):");
    for (const auto& pt : curve->points) std::printf(" %.2f:%.0f", pt.risk, pt.figures.cvar);
    std::printf("\n");
    for (const auto& sw : curve->switch_points) {
      std::printf("  switch at r = %.3f: %s  =>  %s\n", sw.risk,
                  PolicyLine(sw.from, *domain).c_str(), PolicyLine(sw.to, *domain).c_str());
    }
  }
  return 0;
}
