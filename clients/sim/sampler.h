// Sampler: seeded draws from a Domain, and whole episodes under a caller's choice of approaches.
//
// The random stream is the project's own (include/a3p/random.h), so a seed gives the same
// durations on every platform and standard library, and the in-process and over-HTTP
// reproductions see the same episodes.
//
// Thread safety: not safe for concurrent use; give each thread its own Sampler.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "a3p/random.h"
#include "clients/sim/domain.h"

namespace a3p::sim {

using Rng = a3p::Rng;  // include/a3p/random.h

struct Draw {
  double duration = 0.0;
  int mode = 0;   // the true mode that produced it (what an oracle knows)
  int next = -1;  // next state index, -1 for the end
};

struct SimStep {
  int state = 0;
  int approach = -1;  // -1 for a plain state
  Draw draw;
};

class Sampler {
 public:
  Sampler(const Domain& domain, std::uint64_t seed) : domain_(domain), rng_(seed) {}

  // One outcome of `approach` in learning state `state`. REQUIRES: valid indices.
  Draw DrawApproach(int state, int approach);
  // One plain step of `state`. REQUIRES: a plain state.
  Draw DrawPlain(int state);

  // Runs one episode from the start state, asking `choose(state)` for the approach of each
  // learning state; stops at the end or after max_steps steps.
  std::vector<SimStep> Episode(const std::function<int(int state)>& choose, int max_steps = 1000);

  Rng& rng() { return rng_; }
  const Domain& domain() const { return domain_; }

 private:
  double DrawDuration(const ModeSpec& m);
  int DrawNext(const std::vector<Transition>& next);

  const Domain& domain_;
  Rng rng_;
};

}  // namespace a3p::sim
