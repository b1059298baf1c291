// EpisodeAccumulator: turns the steps of one episode into learning outcomes, applying the paper's
// "state-delayed" rewards (docs/learning.md).
//
// A step of a learning state (one with an approach) opens a pending outcome. The durations of the
// plain states that follow are added to it, until the next learning step or the end of the
// episode; then it is released with the next learning state as its next state (or the end). Plain
// steps before the first learning step belong to no learning state and are not learned from.
//
// The pending outcome is plain data (pending()/Restore) so an episode spread over several requests
// can keep it in a database between them.
//
// Thread safety: not safe for concurrent use.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/table.h"

namespace a3p::core {

struct Step {
  std::string state;
  std::optional<std::string> approach;  // absent for a plain state
  double duration = 0.0;
  bool end = false;  // the episode's last step
};

class EpisodeAccumulator {
 public:
  // Feeds one step; returns the outcomes it releases (zero, one, or two when a learning step
  // both releases the previous outcome and ends the episode).
  std::vector<Outcome> Push(const Step& step);

  // The outcome still waiting for its next learning state, if any.
  const std::optional<Outcome>& pending() const { return pending_; }
  void Restore(std::optional<Outcome> pending) { pending_ = std::move(pending); }

 private:
  std::optional<Outcome> pending_;
};

}  // namespace a3p::core
