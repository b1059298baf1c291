#include "core/explore.h"

#include <algorithm>

namespace a3p::core {

double ExplorationUrgency(const Table& table, const std::string& state, const std::string& approach,
                          const ExploreOptions& options) {
  const PairEntry* pair = table.Find(state, approach);
  if (pair == nullptr || pair->n() == 0) return 1.0;
  if (std::find(options.settled.begin(), options.settled.end(), approach) != options.settled.end())
    return 0.0;
  const double least = static_cast<double>(pair->learner().LeastSampledMode());
  return std::clamp(1.0 - least / options.target_samples, 0.0, 1.0);
}

std::string GreedyByQ(const Table& table, const std::string& state,
                      const std::vector<std::string>& approaches) {
  std::string best = approaches.front();
  double best_q = 0.0;
  bool first = true;
  for (const std::string& a : approaches) {
    const PairEntry* p = table.Find(state, a);
    const double q = p == nullptr ? 0.0 : p->q();
    if (first || q < best_q) {
      best_q = q;
      best = a;
      first = false;
    }
  }
  return best;
}

ExploreChoice Explore(const Table& table, const std::string& state,
                      const std::vector<std::string>& approaches, const std::string& greedy,
                      double u1, double u2, const ExploreOptions& options) {
  const double eps = options.epsilon;
  std::vector<double> weight(approaches.size()), urgency(approaches.size());
  double u_max = 0.0;
  double total = 0.0;
  for (std::size_t i = 0; i < approaches.size(); ++i) {
    urgency[i] = ExplorationUrgency(table, state, approaches[i], options);
    u_max = std::max(u_max, urgency[i]);
    weight[i] = eps / static_cast<double>(approaches.size()) + (1.0 - eps) * urgency[i];
    total += weight[i];
  }
  if (u1 >= eps + (1.0 - eps) * u_max) return {greedy, false, ""};
  double x = u2 * total;
  std::size_t pick = approaches.size() - 1;
  for (std::size_t i = 0; i < approaches.size(); ++i) {
    if (x < weight[i]) {
      pick = i;
      break;
    }
    x -= weight[i];
  }
  const PairEntry* pair = table.Find(state, approaches[pick]);
  const char* why = pair == nullptr || pair->n() == 0 ? "untried"
                    : urgency[pick] > 0.0             ? "under-sampled"
                                                      : "epsilon";
  return {approaches[pick], true, why};
}

}  // namespace a3p::core
