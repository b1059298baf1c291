#include "clients/sim/report.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "clients/sim/sampler.h"

namespace a3p::sim {

using nlohmann::ordered_json;

PairError ErrorsOf(const StateSpec& s, const ApproachSpec& a,
                   const std::vector<ModeEstimate>& est) {
  PairError e{s.name, a.name, 0, 0, 0};
  std::vector<std::size_t> order(a.modes.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    return a.modes[x].probability > a.modes[y].probability;
  });
  std::vector<char> used(est.size(), 0);
  for (std::size_t k : order) {
    const ModeSpec& t = a.modes[k];
    auto nearest = [&](bool unused_only) {
      std::size_t best = est.size();
      for (std::size_t i = 0; i < est.size(); ++i) {
        if (unused_only && used[i]) continue;
        if (best == est.size() ||
            std::fabs(est[i].mean - t.mean) < std::fabs(est[best].mean - t.mean))
          best = i;
      }
      return best;
    };
    std::size_t i = nearest(true);
    double p = 0.0;
    if (i < est.size()) {
      used[i] = 1;
      p = est[i].probability;
    } else {
      i = nearest(false);
    }
    const double mean = i < est.size() ? est[i].mean : 0.0;
    const double sd = i < est.size() ? est[i].sd : 0.0;
    e.mse_prob += (p - t.probability) * (p - t.probability);
    e.mse_mean += (mean - t.mean) * (mean - t.mean);
    e.mse_sd += (sd - t.sd) * (sd - t.sd);
  }
  const double m = static_cast<double>(a.modes.size());
  e.mse_prob /= m;
  e.mse_mean /= m;
  e.mse_sd /= m;
  return e;
}

bool IsTrueOutlier(const ApproachSpec& a, int mode) {
  std::size_t main = 0;
  for (std::size_t k = 1; k < a.modes.size(); ++k) {
    if (a.modes[k].probability > a.modes[main].probability) main = k;
  }
  return static_cast<std::size_t>(mode) != main &&
         a.modes[static_cast<std::size_t>(mode)].mean > a.modes[main].mean + 4.0 * a.modes[main].sd;
}

bool IsCheckpoint(std::int64_t episode) {
  return episode <= 1000 ? episode % 10 == 0 : episode % 1000 == 0;
}

void Oracle::Add(int state, int approach, int mode, double duration) {
  m_[{state, approach, mode}].Add(duration);
}

std::vector<PairError> Oracle::Errors(const Domain& d) const {
  std::vector<PairError> out;
  for (std::size_t s = 0; s < d.states.size(); ++s) {
    const StateSpec& spec = d.states[s];
    for (std::size_t a = 0; a < spec.approaches.size(); ++a) {
      std::int64_t total = 0;
      const auto key = [&](std::size_t k) {
        return std::make_tuple(static_cast<int>(s), static_cast<int>(a), static_cast<int>(k));
      };
      for (std::size_t k = 0; k < spec.approaches[a].modes.size(); ++k) {
        const auto it = m_.find(key(k));
        if (it != m_.end()) total += it->second.n();
      }
      std::vector<ModeEstimate> est;
      for (std::size_t k = 0; k < spec.approaches[a].modes.size(); ++k) {
        const auto it = m_.find(key(k));
        if (it == m_.end() || total == 0) continue;
        est.push_back({it->second.mean(), it->second.sd(),
                       static_cast<double>(it->second.n()) / static_cast<double>(total)});
      }
      out.push_back(ErrorsOf(spec, spec.approaches[a], est));
    }
  }
  return out;
}

PolicyRun RunPolicy(const Domain& domain, const DomainPolicy& policy, std::int64_t episodes,
                    std::uint64_t seed) {
  PolicyRun run;
  Sampler sampler(domain, seed);
  run.totals.reserve(static_cast<std::size_t>(episodes));
  for (std::int64_t e = 0; e < episodes; ++e) {
    const auto steps = sampler.Episode([&](int s) { return policy[static_cast<std::size_t>(s)]; });
    double total = 0.0;
    bool outlier = false;
    for (const SimStep& st : steps) {
      total += st.draw.duration;
      if (st.approach >= 0) {
        outlier |= IsTrueOutlier(domain.states[static_cast<std::size_t>(st.state)]
                                     .approaches[static_cast<std::size_t>(st.approach)],
                                 st.draw.mode);
      }
    }
    run.totals.push_back(total);
    run.outlier_episodes += outlier ? 1 : 0;
  }
  return run;
}

std::string PolicyText(const Domain& d, const DomainPolicy& p) {
  ordered_json j = ordered_json::object();
  std::vector<char> seen(d.states.size(), 0);
  std::vector<int> queue{d.start};
  for (std::size_t i = 0; i < queue.size(); ++i) {
    const auto& st = d.states[static_cast<std::size_t>(queue[i])];
    const auto next_of = [&]() -> const std::vector<Transition>& {
      if (!st.learning()) return st.next;
      const auto& a =
          st.approaches[static_cast<std::size_t>(p[static_cast<std::size_t>(queue[i])])];
      j[st.name] = a.name;
      return a.next;
    };
    for (const Transition& t : next_of()) {
      if (t.state >= 0 && !seen[static_cast<std::size_t>(t.state)]) {
        seen[static_cast<std::size_t>(t.state)] = 1;
        queue.push_back(t.state);
      }
    }
  }
  return j.dump();
}

}  // namespace a3p::sim
