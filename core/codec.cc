#include "core/codec.h"

#include <cstring>

namespace a3p::core {

namespace {
constexpr std::int64_t kMagic = 0x54503341;  // "A3PT"
constexpr std::int64_t kVersion = 3;         // 2: cells with ranges, resolution, drift; 3: longest

void EncodeOptions(const TableOptions& o, ByteWriter& w) {
  w.Double(o.q_alpha);
  w.Double(o.q_gamma);
  const LearnerOptions& l = o.learner;
  w.Double(l.paper_outlier_z);
  w.Double(l.paper_merge_p);
  w.Int(l.robust_cells);
  w.Double(l.robust_penalty_nats);
  w.Double(l.robust_effect_nats);
  w.Int(l.robust_confirm_n);
  w.Double(l.robust_prior_cv);
  w.Double(l.robust_prior_weight);
  w.Double(l.robust_gaussian_tolerance);
  w.Double(l.robust_failure_gap_ratio);
  w.Double(l.resolution);
  w.Int(static_cast<std::int64_t>(l.drift.mode));
  w.Double(l.drift.k);
  w.Double(l.drift.h);
  w.Int(l.drift.warmup);
  w.Int(l.drift.max_replay);
}

bool DecodeOptions(ByteReader& r, TableOptions* o) {
  LearnerOptions& l = o->learner;
  std::int64_t cells, confirm, mode;
  const bool ok = r.Double(&o->q_alpha) && r.Double(&o->q_gamma) && r.Double(&l.paper_outlier_z) &&
                  r.Double(&l.paper_merge_p) && r.Int(&cells) && r.Double(&l.robust_penalty_nats) &&
                  r.Double(&l.robust_effect_nats) && r.Int(&confirm) &&
                  r.Double(&l.robust_prior_cv) && r.Double(&l.robust_prior_weight) &&
                  r.Double(&l.robust_gaussian_tolerance) && r.Double(&l.robust_failure_gap_ratio) &&
                  r.Double(&l.resolution) && r.Int(&mode) && r.Double(&l.drift.k) &&
                  r.Double(&l.drift.h) && r.Int(&l.drift.warmup) && r.Int(&l.drift.max_replay);
  if (!ok || cells < 2 || cells > 4096 || confirm < 1 || mode < 0 || mode > 2 ||
      l.drift.max_replay < 1 || l.drift.max_replay > 1 << 20 || !(l.resolution >= 0.0)) {
    return false;
  }
  l.drift.mode = static_cast<DriftMode>(mode);
  l.robust_cells = static_cast<int>(cells);
  l.robust_confirm_n = confirm;
  return true;
}

}  // namespace

std::string EncodeTable(const Table& t) { return t.Encode(); }

StatusOr<Table> DecodeTable(std::string_view bytes) { return Table::Decode(bytes); }

std::string Table::Encode() const {
  std::string out;
  ByteWriter w(&out);
  w.Int(kMagic);
  w.Int(kVersion);
  w.Int(profile_ == Profile::kPaper ? 0 : 1);
  EncodeOptions(options_, w);
  w.Int(entries_);
  w.Int(outcomes_);
  w.Int(static_cast<std::int64_t>(named_next_.size()));
  for (const auto& [s, c] : named_next_) {
    w.String(s);
    w.Int(c);
  }
  w.Int(static_cast<std::int64_t>(states_.size()));
  for (const auto& [state, approaches] : states_) {
    w.String(state);
    w.Int(static_cast<std::int64_t>(approaches.size()));
    for (const auto& [name, p] : approaches) {
      w.String(name);
      w.Int(p.n_);
      w.Double(p.q_);
      w.Int(static_cast<std::int64_t>(p.next_.size()));
      for (const auto& [s, c] : p.next_) {
        w.String(s);
        w.Int(c);
      }
      w.Int(static_cast<std::int64_t>(p.confirmed_.size()));
      for (const ModeInfo& m : p.confirmed_) {
        w.Double(m.mean);
        w.Double(m.sd);
        w.Int(m.n);
        w.Double(m.probability);
        w.Int((m.outlier ? 1 : 0) | (m.tentative ? 2 : 0));
      }
      p.learner_->Encode(w);
    }
  }
  return out;
}

StatusOr<Table> Table::Decode(std::string_view bytes) {
  ByteReader r(bytes);
  const Status bad = DataLossError("table snapshot is truncated or corrupt");
  std::int64_t magic, version, profile;
  if (!r.Int(&magic) || magic != kMagic) return DataLossError("not a table snapshot");

  if (!r.Int(&version)) return bad;
  // Another version's snapshot is not damage: the log is the truth, the caller rebuilds from it.
  if (version != kVersion) return FailedPreconditionError("table snapshot of another version");
  if (!r.Int(&profile) || (profile != 0 && profile != 1)) return bad;
  TableOptions options;
  if (!DecodeOptions(r, &options)) return bad;
  Table t(profile == 0 ? Profile::kPaper : Profile::kRobust, options);
  std::int64_t count;
  if (!r.Int(&t.entries_) || !r.Int(&t.outcomes_) || !r.Int(&count) || count < 0) return bad;
  for (std::int64_t i = 0; i < count; ++i) {
    std::string s;
    std::int64_t c;
    if (!r.String(&s) || !r.Int(&c)) return bad;
    t.named_next_[s] = c;
  }
  if (!r.Int(&count) || count < 0) return bad;
  for (std::int64_t i = 0; i < count; ++i) {
    std::string state;
    std::int64_t na;
    if (!r.String(&state) || !r.Int(&na) || na < 0) return bad;
    auto& approaches = t.states_[state];
    for (std::int64_t a = 0; a < na; ++a) {
      std::string name;
      if (!r.String(&name)) return bad;
      PairEntry p(t.profile_, options.learner);
      std::int64_t nn, nc;
      if (!r.Int(&p.n_) || !r.Double(&p.q_) || !r.Int(&nn) || nn < 0) return bad;
      for (std::int64_t k = 0; k < nn; ++k) {
        std::string s;
        std::int64_t c;
        if (!r.String(&s) || !r.Int(&c)) return bad;
        p.next_[s] = c;
      }
      if (!r.Int(&nc) || nc < 0) return bad;
      for (std::int64_t k = 0; k < nc; ++k) {
        ModeInfo m;
        std::int64_t flags;
        if (!r.Double(&m.mean) || !r.Double(&m.sd) || !r.Int(&m.n) || !r.Double(&m.probability) ||
            !r.Int(&flags)) {
          return bad;
        }
        m.outlier = (flags & 1) != 0;
        m.tentative = (flags & 2) != 0;
        p.confirmed_.push_back(m);
      }
      if (!p.learner_->Decode(r)) return bad;
      approaches.emplace(name, std::move(p));
    }
  }
  if (!r.done()) return bad;
  return t;
}

}  // namespace a3p::core
