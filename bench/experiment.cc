#include "bench/experiment.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/episode.h"
#include "core/moments.h"

namespace a3p::bench {
namespace {

using core::ModeInfo;

// The approach of `state` with the least Q (an approach never tried has Q = 0: optimistic).
int GreedyByQ(const sim::Domain& d, const core::Table& table, int state) {
  const auto& as = d.states[static_cast<std::size_t>(state)].approaches;
  int best = 0;
  double best_q = INFINITY;
  for (std::size_t a = 0; a < as.size(); ++a) {
    const core::PairEntry* p =
        table.Find(d.states[static_cast<std::size_t>(state)].name, as[a].name);
    const double q = p == nullptr ? 0.0 : p->q();
    if (q < best_q) {
      best_q = q;
      best = static_cast<int>(a);
    }
  }
  return best;
}

}  // namespace

std::vector<sim::PairError> TableErrors(const sim::Domain& domain, const core::Table& table) {
  std::vector<sim::PairError> out;
  for (const sim::StateSpec& s : domain.states) {
    for (const sim::ApproachSpec& a : s.approaches) {
      const core::PairEntry* p = table.Find(s.name, a.name);
      std::vector<sim::ModeEstimate> modes;
      if (p != nullptr) {
        for (const ModeInfo& m : p->modes()) {
          if (!m.tentative) modes.push_back({m.mean, m.sd, m.probability});
        }
      }
      out.push_back(sim::ErrorsOf(s, a, modes));
    }
  }
  return out;
}

ExperimentResult RunExperiment(const sim::Domain& domain, const ExperimentOptions& o) {
  ExperimentResult r;
  r.table = std::make_unique<core::Table>(o.profile, o.table);
  core::Table& table = *r.table;
  sim::Sampler sampler(domain, o.seed);
  sim::Rng choice_rng(o.seed ^ 0xa3a3a3a3a3a3a3a3ULL);

  sim::Oracle oracle;
  std::vector<std::vector<std::string>> names(domain.states.size());
  for (std::size_t s = 0; s < domain.states.size(); ++s) {
    for (const auto& a : domain.states[s].approaches) names[s].push_back(a.name);
  }

  auto choose = [&](int state) {
    const std::string& sname = domain.states[static_cast<std::size_t>(state)].name;
    const auto& opts = names[static_cast<std::size_t>(state)];
    const int greedy = GreedyByQ(domain, table, state);
    const double u1 = choice_rng.Uniform();
    const double u2 = choice_rng.Uniform();
    const core::ExploreChoice c = core::Explore(
        table, sname, opts, opts[static_cast<std::size_t>(greedy)], u1, u2, o.explore);
    return domain.ApproachIndex(state, c.approach);
  };

  std::int64_t converged_from = -1;
  const auto true_entries = static_cast<std::int64_t>(domain.TrueEntries());
  for (std::int64_t e = 1; e <= o.episodes; ++e) {
    const std::vector<sim::SimStep> steps = sampler.Episode(choose);
    core::EpisodeAccumulator acc;
    std::tuple<int, int, int> key{-1, -1, -1};  // the true mode of the pending outcome
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const sim::SimStep& st = steps[i];
      const sim::StateSpec& spec = domain.states[static_cast<std::size_t>(st.state)];
      core::Step step{spec.name, std::nullopt, st.draw.duration, i + 1 == steps.size()};
      if (st.approach >= 0)
        step.approach = spec.approaches[static_cast<std::size_t>(st.approach)].name;
      const bool had_pending = acc.pending().has_value();
      const std::vector<core::Outcome> released = acc.Push(step);
      // A learning step releases the previous outcome first, then (at the end) its own.
      std::size_t next = 0;
      if (st.approach >= 0) {
        if (had_pending)
          oracle.Add(std::get<0>(key), std::get<1>(key), std::get<2>(key),
                     released[next++].duration);
        key = {st.state, st.approach, st.draw.mode};
      }
      for (; next < released.size(); ++next) {
        oracle.Add(std::get<0>(key), std::get<1>(key), std::get<2>(key), released[next].duration);
      }
      for (const core::Outcome& out : released) table.Apply(out);
    }
    if (sim::IsCheckpoint(e)) {
      r.entries.emplace_back(e, table.entries());
      if (table.entries() == true_entries) {
        if (converged_from < 0) converged_from = e;
      } else {
        converged_from = -1;
      }
      if (o.progress && e % 10000 == 0) o.progress(e);
    }
  }
  if (converged_from >= 0) r.episodes_to_converge = converged_from;
  r.entries_final = table.entries();
  r.learned = TableErrors(domain, table);

  r.oracle = oracle.Errors(domain);
  return r;
}

sim::DomainPolicy QLearningPolicy(const sim::Domain& domain, const core::Table& table) {
  sim::DomainPolicy p(domain.states.size(), -1);
  for (std::size_t s = 0; s < domain.states.size(); ++s) {
    if (domain.states[s].learning()) p[s] = GreedyByQ(domain, table, static_cast<int>(s));
  }
  return p;
}

sim::DomainPolicy RiskPolicy(const sim::Domain& domain, const core::Table& table, double risk) {
  sim::DomainPolicy p = QLearningPolicy(domain, table);  // for states the risk policy never reaches
  StatusOr<core::TaskModel> model =
      core::ModelFromTable(table, domain.states[static_cast<std::size_t>(domain.start)].name);
  if (!model.ok()) return p;
  const core::PolicyResult best = core::BestPolicy(*model, model->start, risk);
  for (std::size_t i = 0; i < model->states.size(); ++i) {
    if (best.policy[i] < 0) continue;
    const int s = domain.Index(model->states[i].name);
    if (s < 0) continue;
    p[static_cast<std::size_t>(s)] = domain.ApproachIndex(
        s, model->states[i].approaches[static_cast<std::size_t>(best.policy[i])].name);
  }
  return p;
}

core::TaskModel TrueModel(const sim::Domain& domain) {
  // States sorted by name, as ModelFromTable builds them.
  std::vector<std::size_t> order(domain.states.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return domain.states[a].name < domain.states[b].name;
  });
  std::vector<int> index_of(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) index_of[order[k]] = static_cast<int>(k);
  core::TaskModel model;
  for (std::size_t k : order) {
    const sim::StateSpec& s = domain.states[k];
    core::StateModel sm{s.name, {}};
    for (const sim::ApproachSpec& a : s.approaches) {
      core::ApproachModel am{a.name, {}, {}, 0, 0, {}};  // the truth: no sample counts
      for (std::size_t m = 0; m < a.modes.size(); ++m) {
        am.duration.push_back({a.modes[m].probability, a.modes[m].mean, a.modes[m].sd,
                               sim::IsTrueOutlier(a, static_cast<int>(m))});
      }
      for (const sim::Transition& t : a.next) {
        am.next.emplace_back(t.state < 0 ? -1 : index_of[static_cast<std::size_t>(t.state)],
                             t.probability);
      }
      sm.approaches.push_back(std::move(am));
    }
    std::sort(
        sm.approaches.begin(), sm.approaches.end(),
        [](const core::ApproachModel& a, const core::ApproachModel& b) { return a.name < b.name; });
    model.states.push_back(std::move(sm));
  }
  model.start = index_of[static_cast<std::size_t>(domain.start)];
  return model;
}

}  // namespace a3p::bench
