#include "core/episode.h"

namespace a3p::core {

std::vector<Outcome> EpisodeAccumulator::Push(const Step& step) {
  std::vector<Outcome> out;
  if (step.approach.has_value()) {
    if (pending_) {
      pending_->next_state = step.state;
      out.push_back(std::move(*pending_));
    }
    pending_ = Outcome{step.state, *step.approach, step.duration, std::nullopt, false};
  } else if (pending_) {
    pending_->duration += step.duration;
  }
  if (step.end && pending_) {
    pending_->end = true;
    out.push_back(std::move(*pending_));
  }
  if (step.end) pending_.reset();
  return out;
}

}  // namespace a3p::core
