// a3p-corridor: the corridor simulator, a client of a3pd over HTTP (SPEC §7).
//
//   a3p-corridor [--server URL] [--robot ID] [--task ID] [--episodes N] [--seed S]
//                [--domain FILE] [--robots N] [--quiet]
//
// Each simulated robot runs the domain's task as a TaskMachine: its approaches draw their
// durations from the domain (so the time reported is simulated, not waited for), and every
// learning state asks the daemon which approach to take with the paper's behaviour (greedy on
// Q-learning, with the exploration rule; the rule's uniforms come from the seed, so a run is
// reproducible and, for one robot, learns the same table as bench/reproduce in process). With
// --robots N the fleet runs in parallel, robot i as ID-i. At the end it prints what the first
// robot's table learned: entries, the policies at r = 1 and r = 0, and the risk curve.
#include <unistd.h>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "a3p/client.h"
#include "a3p/task_machine.h"
#include "clients/sim/domain.h"
#include "clients/sim/sampler.h"

namespace {

using namespace a3p;

[[noreturn]] void Usage(const std::string& why) {
  std::fprintf(stderr,
               "a3p-corridor: %s\nusage: a3p-corridor [--server URL] [--robot ID] [--task ID] "
               "[--episodes N] [--seed S] [--domain FILE] [--robots N] [--quiet]\n",
               why.c_str());
  std::exit(2);
}

long PositiveInt(const std::string& flag, const char* v) {
  char* end = nullptr;
  const long x = std::strtol(v, &end, 10);
  if (end == v || *end != '\0' || x <= 0) Usage(flag + " needs a positive integer");
  return x;
}

// The machine of one simulated robot over `domain`.
client::TaskMachine BuildMachine(client::Client* c, const std::string& robot,
                                 const std::string& task, const sim::Domain& d,
                                 sim::Sampler* sampler) {
  client::TaskMachine m(c, robot, task);
  for (std::size_t s = 0; s < d.states.size(); ++s) {
    const sim::StateSpec& spec = d.states[s];
    std::map<std::string, std::string> transitions{{"$end", ""}};
    for (const sim::StateSpec& other : d.states) transitions[other.name] = other.name;
    auto label = [&d](int next) {
      return next < 0 ? std::string("$end") : d.states[static_cast<std::size_t>(next)].name;
    };
    if (spec.learning()) {
      std::vector<std::pair<std::string, client::Action>> approaches;
      for (std::size_t a = 0; a < spec.approaches.size(); ++a) {
        approaches.emplace_back(spec.approaches[a].name, [sampler, s, a, label] {
          const sim::Draw draw = sampler->DrawApproach(static_cast<int>(s), static_cast<int>(a));
          return client::StepResult{label(draw.next), draw.duration};
        });
      }
      m.AddLearningState(spec.name, std::move(approaches), transitions);
    } else {
      m.AddPlainState(
          spec.name,
          [sampler, s, label] {
            const sim::Draw draw = sampler->DrawPlain(static_cast<int>(s));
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

}  // namespace

int main(int argc, char** argv) {
  std::string server =
      std::getenv("A3P_SERVER") != nullptr ? std::getenv("A3P_SERVER") : "http://127.0.0.1:7433";
  std::string robot = "pr2", task = "corridor", domain_path = sim::BundledDomainPath("corridor");
  long episodes = 2000, robots = 1;
  std::uint64_t seed = 1;
  bool quiet = false;
  for (int i = 1; i < argc; ++i) {
    const std::string f = argv[i];
    if (f == "--help" || f == "-h") {
      std::printf(
          "usage: a3p-corridor [--server URL] [--robot ID] [--task ID] [--episodes N] [--seed S] "
          "[--domain FILE] [--robots N] [--quiet]\n");
      return 0;
    }
    if (f == "--quiet") {
      quiet = true;
      continue;
    }
    if (i + 1 >= argc) Usage(f + " needs a value");
    const char* v = argv[++i];
    if (f == "--server")
      server = v;
    else if (f == "--robot")
      robot = v;
    else if (f == "--task")
      task = v;
    else if (f == "--episodes")
      episodes = PositiveInt(f, v);
    else if (f == "--seed")
      seed = static_cast<std::uint64_t>(PositiveInt(f, v));
    else if (f == "--domain")
      domain_path = v;
    else if (f == "--robots")
      robots = PositiveInt(f, v);
    else
      Usage("unknown option " + f);
  }
  const StatusOr<sim::Domain> domain = sim::LoadDomain(domain_path);
  if (!domain.ok()) {
    std::fprintf(stderr, "a3p-corridor: %s\n", domain.status().ToString().c_str());
    return 1;
  }
  client::ClientOptions options;
  options.server = server;
  client::Client c(options);
  if (Status s = c.Health(); !s.ok()) {
    std::fprintf(stderr, "a3p-corridor: no daemon at %s: %s\n", server.c_str(),
                 s.ToString().c_str());
    return 1;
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
  std::printf("  %-14s %-8s %7s %9s  modes: mean +- sd (probability)\n", "state", "approach", "n",
              "Q (s)");
  for (const auto& s : table->states) {
    for (const auto& p : s.approaches) {
      std::printf("  %-14s %-8s %7lld %9.1f ", s.state.c_str(), p.approach.c_str(),
                  static_cast<long long>(p.n), p.q);
      for (const auto& m : p.modes) {
        std::printf(" %.1f+-%.1f (%.3f%s%s)", m.mean, m.sd, m.probability,
                    m.outlier ? ", outlier" : "", m.tentative ? ", tentative" : "");
      }
      std::printf("\n");
    }
  }
  for (double r : {1.0, 0.0}) {
    StatusOr<client::PolicyAnswer> p = c.Policy(first, task, r);
    if (!p.ok()) continue;
    std::printf("policy at r = %g: %s   expected %.1f s, CVaR %.1f s, outlier probability %.3f\n",
                r, PolicyLine(p->policy, *domain).c_str(), p->figures.expected_time,
                p->figures.cvar, p->figures.outlier_probability);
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
