#include "clients/sim/sampler.h"

#include <cmath>

namespace a3p::sim {

double Sampler::DrawDuration(const ModeSpec& m) {
  // Durations are positive: a draw at or below zero (a mode whose sd reaches zero) is redrawn.
  for (;;) {
    const double x = m.mean + m.sd * rng_.Normal();
    if (x > 0.0) return x;
  }
}

int Sampler::DrawNext(const std::vector<Transition>& next) {
  if (next.size() == 1) return next[0].state;
  double u = rng_.Uniform();
  for (const Transition& t : next) {
    if (u < t.probability) return t.state;
    u -= t.probability;
  }
  return next.back().state;
}

Draw Sampler::DrawApproach(int state, int approach) {
  const ApproachSpec& a = domain_.states[static_cast<std::size_t>(state)]
                              .approaches[static_cast<std::size_t>(approach)];
  Draw d;
  double u = rng_.Uniform();
  d.mode = static_cast<int>(a.modes.size()) - 1;
  for (std::size_t k = 0; k < a.modes.size(); ++k) {
    if (u < a.modes[k].probability) {
      d.mode = static_cast<int>(k);
      break;
    }
    u -= a.modes[k].probability;
  }
  d.duration = DrawDuration(a.modes[static_cast<std::size_t>(d.mode)]);
  d.next = DrawNext(a.next);
  return d;
}

Draw Sampler::DrawPlain(int state) {
  const StateSpec& s = domain_.states[static_cast<std::size_t>(state)];
  return {DrawDuration(s.duration), 0, DrawNext(s.next)};
}

std::vector<SimStep> Sampler::Episode(const std::function<int(int)>& choose, int max_steps) {
  std::vector<SimStep> steps;
  int state = domain_.start;
  while (state >= 0 && static_cast<int>(steps.size()) < max_steps) {
    SimStep step;
    step.state = state;
    if (domain_.states[static_cast<std::size_t>(state)].learning()) {
      step.approach = choose(state);
      step.draw = DrawApproach(state, step.approach);
    } else {
      step.draw = DrawPlain(state);
    }
    steps.push_back(step);
    state = step.draw.next;
  }
  return steps;
}

}  // namespace a3p::sim
