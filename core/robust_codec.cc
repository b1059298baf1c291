// The robust learner's snapshot encoding (core/bytes.h; the contract is in core/learner.h).
#include "core/robust_learner.h"

namespace a3p::core {

void RobustLearner::Encode(ByteWriter& w) const {
  w.Int(n_);
  w.Int(seen_);
  w.Int(next_regroup_);
  w.Int(static_cast<std::int64_t>(cells_.size()));
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    EncodeCell(cells_[i], w);
    w.Int(static_cast<std::int64_t>(group_of_[i]));
  }
  w.Int(static_cast<std::int64_t>(groups_.size()));
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    w.Moments(groups_[g]);
    w.Int(gaussian_[g]);
  }
  res_.Encode(w);
  detector_.Encode(w);
  w.Int(static_cast<std::int64_t>(recent_.size()));
  for (double x : recent_) w.Double(x);
  w.Int(last_drift_ ? 1 : 0);
  if (last_drift_) EncodeDriftInfo(*last_drift_, w);
}

bool RobustLearner::Decode(ByteReader& r) {
  std::int64_t cells, groups, recent, has_drift;
  if (!r.Int(&n_) || !r.Int(&seen_) || !r.Int(&next_regroup_) || !r.Int(&cells) || cells < 0 ||
      cells > o_.robust_cells) {
    return false;
  }
  cells_.assign(static_cast<std::size_t>(cells), Cell());
  group_of_.assign(static_cast<std::size_t>(cells), 0);
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    std::int64_t g;
    if (!DecodeCell(r, &cells_[i]) || !r.Int(&g) || g < 0 || g >= cells) return false;
    group_of_[i] = static_cast<std::size_t>(g);
  }
  if (!r.Int(&groups) || groups < 0 || groups > cells) return false;
  groups_.assign(static_cast<std::size_t>(groups), Moments());
  gaussian_.assign(static_cast<std::size_t>(groups), 0);
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    std::int64_t flag;
    if (!r.Moments(&groups_[g]) || !r.Int(&flag)) return false;
    gaussian_[g] = flag != 0 ? 1 : 0;
  }
  for (std::size_t g : group_of_) {
    if (g >= groups_.size()) return false;
  }
  if (!res_.Decode(r) || !detector_.Decode(r) || !r.Int(&recent) || recent < 0 ||
      recent > o_.drift.max_replay + 1) {
    return false;
  }
  recent_.clear();
  for (std::int64_t i = 0; i < recent; ++i) {
    double x;
    if (!r.Double(&x)) return false;
    recent_.push_back(x);
  }
  if (!r.Int(&has_drift)) return false;
  last_drift_.reset();
  if (has_drift != 0) {
    DriftInfo d;
    if (!DecodeDriftInfo(r, &d)) return false;
    last_drift_ = d;
  }
  return true;
}

}  // namespace a3p::core
