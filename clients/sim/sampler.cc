#include "clients/sim/sampler.h"

#include <cmath>
#include <numbers>

namespace a3p::sim {
namespace {

std::uint64_t SplitMix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

Rng::Rng(std::uint64_t seed) {
  for (auto& s : s_) s = SplitMix64(seed);
}

std::uint64_t Rng::Next() {  // xoshiro256** (Blackman and Vigna, 2018)
  const std::uint64_t result = Rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = Rotl(s_[3], 45);
  return result;
}

double Rng::Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

double Rng::Normal() {
  // Box-Muller, one value per call: no cached state, so the stream is a plain function of draws.
  const double u1 = 1.0 - Uniform();  // (0, 1]
  const double u2 = Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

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
