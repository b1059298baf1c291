// The exploration rule (docs/learning.md), as a pure function of the table and two uniform draws.
//
// epsilon-greedy with epsilon = 0.1, raised for under-sampled pairs: an approach whose least
// sampled counted mode has n < N (N = 1000, the paper's figure) has urgency u = 1 - n / N, an
// approach never tried has u = 1. In a state whose approaches have largest urgency u_max,
//
//   P(explore)          = epsilon + (1 - epsilon) u_max
//   P(a | explore)      proportional to epsilon / |A| + (1 - epsilon) u_a
//
// so a fresh state is all exploration, a learned one falls back to plain epsilon-greedy, and while
// exploring the approaches that need samples most are drawn most. The paper's modes count here as
// the profile defines them (robust: confirmed modes only, so a tentative tail cell does not hold
// the rate up for ever).
//
// Settled approaches (the robust profile, greedy by the policy at a risk r): an approach whose
// figure at r is clearly worse than the best's — their 95 % intervals do not overlap — has
// urgency 0 whatever its sample count: more samples of it would not change the answer, and a
// robot that acts at r would pay for them. It is still drawn by epsilon, as any approach is.
#pragma once

#include <string>
#include <vector>

#include "core/table.h"

namespace a3p::core {

struct ExploreOptions {
  double epsilon = 0.1;
  double target_samples = 1000.0;    // N
  std::vector<std::string> settled;  // approaches of urgency 0 (see above)
};

struct ExploreChoice {
  std::string approach;
  bool explored = false;
  // Why it explored: "untried" (no outcome yet), "under-sampled" (urgency > 0) or "epsilon";
  // empty when it did not.
  std::string why;
};

// The urgency u_a of one approach in `state` (1 when the table has no outcome for it).
double ExplorationUrgency(const Table& table, const std::string& state, const std::string& approach,
                          const ExploreOptions& options = {});

// The greedy choice of the paper's Q-learning among `approaches` (REQUIRES: not empty): the least
// Q (expected time-to-go); an untried approach has Q = 0, optimistic, so it is tried first. Ties
// go to the first in order.
std::string GreedyByQ(const Table& table, const std::string& state,
                      const std::vector<std::string>& approaches);

// Chooses among `approaches` (REQUIRES: not empty; contains `greedy`): explores with the
// probability above, else returns `greedy`. u1, u2 are independent uniforms in [0, 1).
ExploreChoice Explore(const Table& table, const std::string& state,
                      const std::vector<std::string>& approaches, const std::string& greedy,
                      double u1, double u2, const ExploreOptions& options = {});

}  // namespace a3p::core
