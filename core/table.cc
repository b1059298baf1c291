#include "core/table.h"

#include <algorithm>
#include <cmath>

namespace a3p::core {
namespace {

std::vector<ModeInfo> Confirmed(const ModeLearner& l) {
  std::vector<ModeInfo> m = l.Modes();
  std::erase_if(m, [](const ModeInfo& x) { return x.tentative; });
  return m;
}

std::size_t Nearest(const std::vector<ModeInfo>& modes, double mean) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < modes.size(); ++i) {
    if (std::fabs(modes[i].mean - mean) < std::fabs(modes[best].mean - mean)) best = i;
  }
  return best;
}

// Names the change from `before` to `after` (counted modes of one pair) as events.
void DescribeChange(const std::vector<ModeInfo>& before, const std::vector<ModeInfo>& after,
                    const Outcome& o, std::int64_t entries, std::vector<Event>* events) {
  auto emit = [&](EventKind k, double mean) {
    events->push_back({k, o.state, o.approach, mean, entries, std::nullopt});
  };
  if (after.empty()) {
    for (const ModeInfo& b : before) emit(EventKind::kModeRetired, b.mean);
    return;
  }
  std::vector<int> merged_into(after.size(), 0);
  for (const ModeInfo& b : before) ++merged_into[Nearest(after, b.mean)];
  for (std::size_t a = 0; a < after.size(); ++a) {
    if (merged_into[a] >= 2) {
      emit(EventKind::kModeMerged, after[a].mean);
    } else if (merged_into[a] == 0) {
      if (before.empty()) {
        emit(EventKind::kModeCreated, after[a].mean);
        continue;
      }
      const ModeInfo& b = before[Nearest(before, after[a].mean)];
      const bool far = std::fabs(after[a].mean - b.mean) > 4.0 * std::max(b.sd, after[a].sd);
      emit(far ? EventKind::kModeCreated : EventKind::kModeSplit, after[a].mean);
    }
  }
}

}  // namespace

std::string_view EventKindName(EventKind k) {
  switch (k) {
    case EventKind::kModeCreated:
      return "mode_created";
    case EventKind::kModeMerged:
      return "mode_merged";
    case EventKind::kModeSplit:
      return "mode_split";
    case EventKind::kModeRetired:
      return "mode_retired";
    case EventKind::kDrift:
      return "drift";
  }
  return "unknown";
}

std::optional<EventKind> ParseEventKind(std::string_view name) {
  for (EventKind k : {EventKind::kModeCreated, EventKind::kModeMerged, EventKind::kModeSplit,
                      EventKind::kModeRetired, EventKind::kDrift}) {
    if (EventKindName(k) == name) return k;
  }
  return std::nullopt;
}

PairEntry::PairEntry(Profile profile, const LearnerOptions& options)
    : learner_(MakeLearner(profile, options)) {}

PairEntry::PairEntry(const PairEntry& o)
    : learner_(o.learner_->Clone()), n_(o.n_), q_(o.q_), next_(o.next_), confirmed_(o.confirmed_) {}

std::map<std::string, double> PairEntry::next_probabilities() const {
  std::map<std::string, double> p;
  std::int64_t total = 0;
  for (const auto& [s, c] : next_) total += c;
  for (const auto& [s, c] : next_) p[s] = static_cast<double>(c) / static_cast<double>(total);
  return p;
}

bool PairEntry::Equals(const PairEntry& o) const {
  return n_ == o.n_ && q_ == o.q_ && next_ == o.next_ && learner_->Equals(*o.learner_);
}

Table::Table(Profile profile, TableOptions options) : profile_(profile), options_(options) {}

const PairEntry* Table::Find(const std::string& state, const std::string& approach) const {
  const auto s = states_.find(state);
  if (s == states_.end()) return nullptr;
  const auto a = s->second.find(approach);
  return a == s->second.end() ? nullptr : &a->second;
}

double Table::StateValue(const std::string& state) const {
  const auto s = states_.find(state);
  if (s == states_.end()) return 0.0;
  double v = 0.0;
  bool any = false;
  for (const auto& [name, pair] : s->second) {
    v = any ? std::min(v, pair.q_) : pair.q_;
    any = true;
  }
  return v;
}

void Table::Apply(const Outcome& o, std::vector<Event>* events) {
  auto& approaches = states_[o.state];
  auto it = approaches.find(o.approach);
  if (it == approaches.end()) {
    it = approaches.try_emplace(o.approach, profile_, options_.learner).first;
  }
  PairEntry& pair = it->second;

  // An outcome with neither next_state nor end counts as the end: docs/contract.md §3 says so for
  // tasks that name next states elsewhere, and a task that never does has no graph, which is the
  // same.
  const bool ends = o.end || !o.next_state.has_value();
  const std::string& next = ends ? kEnd : *o.next_state;
  if (!ends) ++named_next_[next];
  ++pair.next_[next];

  const double target = o.duration + options_.q_gamma * (ends ? 0.0 : StateValue(next));
  pair.q_ += options_.q_alpha * (target - pair.q_);
  ++pair.n_;
  ++outcomes_;

  const Change change = pair.learner_->Add(o.duration);
  if (change == Change::kRefined) return;
  // `confirmed_` is refreshed only on a change of shape, so its means may trail refinements; that
  // is enough to name the change.
  std::vector<ModeInfo> after = Confirmed(*pair.learner_);
  entries_ +=
      static_cast<std::int64_t>(after.size()) - static_cast<std::int64_t>(pair.confirmed_.size());
  if (events != nullptr && change == Change::kDrifted) {
    const std::optional<DriftInfo> d = pair.learner_->LastDrift();
    events->push_back(
        {EventKind::kDrift, o.state, o.approach, d ? d->after.mean : o.duration, entries_, d});
  }
  if (events != nullptr) DescribeChange(pair.confirmed_, after, o, entries_, events);
  pair.confirmed_ = std::move(after);
}

bool Table::Equals(const Table& o) const {
  if (profile_ != o.profile_ || entries_ != o.entries_ || outcomes_ != o.outcomes_ ||
      named_next_ != o.named_next_ || states_.size() != o.states_.size()) {
    return false;
  }
  for (auto a = states_.begin(), b = o.states_.begin(); a != states_.end(); ++a, ++b) {
    if (a->first != b->first || a->second.size() != b->second.size()) return false;
    for (auto x = a->second.begin(), y = b->second.begin(); x != a->second.end(); ++x, ++y) {
      if (x->first != y->first || !x->second.Equals(y->second)) return false;
    }
  }
  return true;
}

}  // namespace a3p::core
