#include "server/service/history.h"

#include <algorithm>

#include "core/bytes.h"
#include "core/model_codec.h"
#include "core/policy.h"

namespace a3p::server {

std::uint32_t History::PairIndex(const std::string& state, const std::string& approach) {
  for (std::size_t i = 0; i < pairs_.size(); ++i) {
    if (pairs_[i].first == state && pairs_[i].second == approach)
      return static_cast<std::uint32_t>(i);
  }
  pairs_.emplace_back(state, approach);
  recent_.resize(pairs_.size());
  return static_cast<std::uint32_t>(pairs_.size() - 1);
}

void History::AddDuration(const std::string& state, const std::string& approach, double seconds) {
  Ring& r = recent_[PairIndex(state, approach)];
  if (r.values.size() < kRecent) {
    r.values.push_back(static_cast<float>(seconds));
    return;
  }
  r.values[r.next] = static_cast<float>(seconds);
  r.next = (r.next + 1) % kRecent;
}

std::vector<std::vector<float>> History::recent() const {
  std::vector<std::vector<float>> out(pairs_.size());
  for (std::size_t p = 0; p < recent_.size(); ++p) {
    const Ring& r = recent_[p];
    out[p].assign(r.values.begin() + static_cast<std::ptrdiff_t>(r.next), r.values.end());
    out[p].insert(out[p].end(), r.values.begin(),
                  r.values.begin() + static_cast<std::ptrdiff_t>(r.next));
  }
  return out;
}

HistoryPoint History::Sample(const core::Table& table, const std::optional<std::string>& start,
                             std::int64_t at_ms, std::int64_t received_ms, std::int64_t log_id,
                             bool with_policies) {
  HistoryPoint p{at_ms, received_ms, log_id, table.outcomes(), table.entries(), {}, {}, nullptr};
  for (const auto& [state, approaches] : table.states()) {
    for (const auto& [approach, entry] : approaches) {
      PairSample s{PairIndex(state, approach), entry.n(), static_cast<float>(entry.q()), {}};
      for (const core::ModeInfo& m : entry.modes()) {
        if (m.tentative) continue;
        s.modes.push_back({static_cast<float>(m.mean), static_cast<float>(m.sd),
                           static_cast<float>(m.probability), m.outlier});
      }
      p.pairs.push_back(std::move(s));
    }
  }
  if (!with_policies || table.states().size() > kMaxPolicyStates) return p;
  double candidates = 1;
  for (const auto& [state, approaches] : table.states())
    candidates *= static_cast<double>(std::max<std::size_t>(approaches.size(), 1));
  if (candidates > kMaxPolicyCandidates) return p;
  StatusOr<core::TaskModel> model = core::ModelFromTable(table, start);
  if (!model.ok()) return p;
  p.pending = std::make_shared<const PendingPolicies>(PendingPolicies{*std::move(model)});
  return p;
}

std::optional<std::vector<SearchedPolicy>> History::Search(const PendingPolicies& p,
                                                           const std::function<bool()>& cancelled) {
  const core::TaskModel& model = p.model;
  core::PolicyOptions options;
  options.propagation.cancelled = cancelled;
  std::vector<SearchedPolicy> out;
  for (const double risk : kRiskLevels) {
    const core::PolicyResult r =
        core::BestPolicy(model, model.start, risk, std::nullopt, -1, options);
    if (cancelled()) return std::nullopt;  // incomplete answers are not kept
    SearchedPolicy ps{static_cast<float>(risk),
                      static_cast<float>(r.figures.expected_time),
                      static_cast<float>(r.figures.cvar),
                      {}};
    for (std::size_t s = 0; s < r.policy.size(); ++s) {
      if (r.policy[s] < 0) continue;
      const core::StateModel& sm = model.states[s];
      ps.choices.emplace_back(sm.name, sm.approaches[static_cast<std::size_t>(r.policy[s])].name);
    }
    out.push_back(std::move(ps));
  }
  return out;
}

std::size_t History::PendingCount() const {
  return static_cast<std::size_t>(std::count_if(
      points_.begin(), points_.end(), [](const HistoryPoint& p) { return p.pending != nullptr; }));
}

std::vector<std::shared_ptr<const PendingPolicies>> History::Pending() const {
  std::vector<std::shared_ptr<const PendingPolicies>> out;
  for (const HistoryPoint& p : points_) {
    if (p.pending) out.push_back(p.pending);
  }
  return out;
}

bool History::Fill(const std::shared_ptr<const PendingPolicies>& model,
                   const std::vector<SearchedPolicy>& policies) {
  for (HistoryPoint& p : points_) {
    if (p.pending != model) continue;
    p.pending.reset();
    for (const SearchedPolicy& sp : policies) {
      PolicySample ps{sp.risk, sp.expected_time, sp.cvar, {}};
      for (const auto& [state, approach] : sp.choices) {
        ps.choices.push_back(PairIndex(state, approach));
      }
      p.policies.push_back(std::move(ps));
    }
    return true;
  }
  return false;
}

void History::Record(const core::Table& table, const std::optional<std::string>& start,
                     std::int64_t at_ms, std::int64_t received_ms, std::int64_t log_id) {
  last_at_ms_ = std::max(last_at_ms_, at_ms);
  const std::int64_t outcomes = table.outcomes();
  const std::int64_t before = points_.empty() ? 0 : points_.back().outcomes;
  if (outcomes == 0 || outcomes / stride_ == before / stride_) return;
  // Policies cost milliseconds on the writer: computed when the entries changed since the last
  // point that has them, and at every kPolicyEvery-th point of the grid.
  const bool with_policies =
      table.entries() != policy_entries_ || (outcomes / stride_) % kPolicyEvery == 0;
  points_.push_back(Sample(table, start, at_ms, received_ms, log_id, with_policies));
  if (points_.back().pending) policy_entries_ = points_.back().entries;
  if (points_.size() <= kMaxPoints) return;
  // Sample half as often from now on, and keep the first point of each new stride's bucket:
  // every other point, aligned on the outcome grid, so the points of every kPolicyEvery-th
  // bucket (those with policies) survive, and older points end up all with policies.
  stride_ *= 2;
  std::vector<HistoryPoint> kept;
  std::int64_t bucket = -1;
  for (HistoryPoint& p : points_) {
    if (p.outcomes / stride_ == bucket) continue;
    bucket = p.outcomes / stride_;
    kept.push_back(std::move(p));
  }
  points_ = std::move(kept);
}

void History::AddEvent(HistoryEvent e) {
  const auto drift = [](const HistoryEvent& h) {
    return !h.definition && h.event.kind == core::EventKind::kDrift;
  };
  drift_events_ += drift(e) ? 1 : 0;
  events_.push_back(std::move(e));
  if (events_.size() <= kMaxEvents) return;
  drift_events_ -= drift(events_.front()) ? 1 : 0;
  events_.pop_front();
}

// ---------------------------------------------------------------------------------------------
// Snapshot codec: floats travel as doubles (exact), counts are checked against the bytes left.

void History::Encode(std::string* out) const {
  core::ByteWriter w(out);
  w.Int(stride_);
  w.Int(last_at_ms_);
  w.Int(policy_entries_);
  w.Int(static_cast<std::int64_t>(pairs_.size()));
  for (const auto& [state, approach] : pairs_) {
    w.String(state);
    w.String(approach);
  }
  w.Int(static_cast<std::int64_t>(points_.size()));
  for (const HistoryPoint& p : points_) {
    w.Int(p.at_ms);
    w.Int(p.received_ms);
    w.Int(p.log_id);
    w.Int(p.outcomes);
    w.Int(p.entries);
    w.Int(static_cast<std::int64_t>(p.pairs.size()));
    for (const PairSample& s : p.pairs) {
      w.Int(s.pair);
      w.Int(s.n);
      w.Double(s.q);
      w.Int(static_cast<std::int64_t>(s.modes.size()));
      for (const ModeSample& m : s.modes) {
        w.Double(m.mean);
        w.Double(m.sd);
        w.Double(m.probability);
        w.Int(m.outlier ? 1 : 0);
      }
    }
    w.Int(static_cast<std::int64_t>(p.policies.size()));
    for (const PolicySample& ps : p.policies) {
      w.Double(ps.risk);
      w.Double(ps.expected_time);
      w.Double(ps.cvar);
      w.Int(static_cast<std::int64_t>(ps.choices.size()));
      for (const std::uint32_t c : ps.choices) w.Int(c);
    }
    w.Int(p.pending ? 1 : 0);  // a model still to be searched travels with its point
    if (p.pending) core::EncodeTaskModel(p.pending->model, w);
  }
  for (const std::vector<float>& durations : recent()) {
    w.Int(static_cast<std::int64_t>(durations.size()));
    for (const float d : durations) w.Double(d);
  }
}

namespace {

bool Float(core::ByteReader& r, float* f) {
  double d;
  if (!r.Double(&d)) return false;
  *f = static_cast<float>(d);
  return true;
}

bool Index(core::ByteReader& r, std::size_t limit, std::uint32_t* i) {
  std::int64_t v;
  if (!r.Int(&v) || v < 0 || static_cast<std::uint64_t>(v) >= limit) return false;
  *i = static_cast<std::uint32_t>(v);
  return true;
}

}  // namespace

bool History::Decode(std::string_view bytes) {
  core::ByteReader r(bytes);
  std::size_t n;
  policy_entries_ = -1;
  if (!r.Int(&stride_) || stride_ < 1 || !r.Int(&last_at_ms_) || !r.Int(&policy_entries_) ||
      !r.Count(16, &n)) {
    return false;
  }
  pairs_.assign(n, {});
  for (auto& [state, approach] : pairs_) {
    if (!r.String(&state) || !r.String(&approach)) return false;
  }
  if (!r.Count(56, &n)) return false;
  points_.assign(n, {});
  for (HistoryPoint& p : points_) {
    std::size_t k;
    if (!r.Int(&p.at_ms) || !r.Int(&p.received_ms) || !r.Int(&p.log_id) || !r.Int(&p.outcomes) ||
        !r.Int(&p.entries) || !r.Count(32, &k)) {
      return false;
    }
    p.pairs.assign(k, {});
    for (PairSample& s : p.pairs) {
      std::size_t modes;
      if (!Index(r, pairs_.size(), &s.pair) || !r.Int(&s.n) || !Float(r, &s.q) ||
          !r.Count(32, &modes)) {
        return false;
      }
      s.modes.assign(modes, {});
      for (ModeSample& m : s.modes) {
        std::int64_t outlier;
        if (!Float(r, &m.mean) || !Float(r, &m.sd) || !Float(r, &m.probability) ||
            !r.Int(&outlier)) {
          return false;
        }
        m.outlier = outlier != 0;
      }
    }
    if (!r.Count(32, &k)) return false;
    p.policies.assign(k, {});
    for (PolicySample& ps : p.policies) {
      std::size_t choices;
      if (!Float(r, &ps.risk) || !Float(r, &ps.expected_time) || !Float(r, &ps.cvar) ||
          !r.Count(8, &choices)) {
        return false;
      }
      ps.choices.assign(choices, 0);
      for (std::uint32_t& c : ps.choices) {
        if (!Index(r, pairs_.size(), &c)) return false;
      }
    }
    std::int64_t pending;
    if (!r.Int(&pending)) return false;
    if (pending != 0) {
      PendingPolicies model;
      if (!core::DecodeTaskModel(r, &model.model)) return false;
      p.pending = std::make_shared<const PendingPolicies>(std::move(model));
    }
  }
  recent_.assign(pairs_.size(), {});
  for (Ring& ring : recent_) {
    std::size_t k;
    if (!r.Count(8, &k) || k > kRecent) return false;
    ring.values.assign(k, 0);
    for (float& d : ring.values) {
      if (!Float(r, &d)) return false;
    }
  }
  return r.done();
}

}  // namespace a3p::server
