// The `paper` profile: docs/contract.md §2 rules 1-4, the paper's rules as written.
//
//   1. each mode keeps Moments (n, mean, M2), updated with Welford's method;
//   2. z_k = |x - mean_k| / sd_k (sd 1 for a mode of one sample, the paper's N(x, 1)); x joins the
//      mode of smallest z_k if that is <= 4, else starts a new mode N(x, 1);
//   3. after each update every pair of modes with n >= 2 each is compared by Welch's t-test and
//      merged (exactly) when p >= 0.01 - the paper prints p < 0.01; see docs/learning.md;
//   4. probabilities are n_k / sum n.
//
// Rule 3 is applied incrementally, with the same result as testing every pair: only the mode that
// just changed can have a new p against the others, so it alone is tested, again after each merge.
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/learner.h"
#include "core/welch.h"

namespace a3p::core {
namespace {

class PaperLearner final : public ModeLearner {
 public:
  explicit PaperLearner(const LearnerOptions& o) : z_(o.paper_outlier_z), p_(o.paper_merge_p) {}

  Change Add(double x) override {
    longest_ = std::max(longest_, x);
    std::size_t best = modes_.size();
    double best_z = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < modes_.size(); ++k) {
      const double z = ZScore(modes_[k], x);
      if (z < best_z) {
        best_z = z;
        best = k;
      }
    }
    bool changed = false;
    std::size_t c;
    if (best < modes_.size() && best_z <= z_) {
      modes_[best].Add(x);
      c = best;
    } else {
      modes_.push_back(Moments::Of(x));
      c = modes_.size() - 1;
      changed = true;
    }
    return MergeCascade(c) || changed ? Change::kReshaped : Change::kRefined;
  }

  std::vector<ModeInfo> Modes() const override {
    std::vector<ModeInfo> out;
    out.reserve(modes_.size());
    for (const Moments& m : modes_) out.push_back({m.mean(), Sd(m), m.n(), 0.0, false, false});
    internal::FinishModes(out);
    return out;
  }

  std::int64_t LeastSampledMode() const override {
    std::int64_t least = 0;
    for (std::size_t k = 0; k < modes_.size(); ++k) {
      least = k == 0 ? modes_[k].n() : std::min(least, modes_[k].n());
    }
    return least;
  }

  double Longest() const override { return longest_; }
  std::unique_ptr<ModeLearner> Clone() const override {
    return std::make_unique<PaperLearner>(*this);
  }
  bool Equals(const ModeLearner& other) const override {
    const auto* o = dynamic_cast<const PaperLearner*>(&other);
    return o != nullptr && o->modes_ == modes_ && o->z_ == z_ && o->p_ == p_ &&
           o->longest_ == longest_;
  }
  Profile profile() const override { return Profile::kPaper; }

  void Encode(ByteWriter& w) const override {
    w.Int(static_cast<std::int64_t>(modes_.size()));
    for (const Moments& m : modes_) w.Moments(m);
    w.Double(longest_);
  }
  bool Decode(ByteReader& r) override {
    std::int64_t n;
    if (!r.Int(&n) || n < 0 || n > (1 << 24)) return false;
    modes_.assign(static_cast<std::size_t>(n), Moments());
    for (Moments& m : modes_) {
      if (!r.Moments(&m) || m.n() < 1) return false;
    }
    return r.Double(&longest_) && longest_ >= 0.0;
  }

 private:
  static double Sd(const Moments& m) { return m.n() == 1 ? 1.0 : m.sd(); }

  static double ZScore(const Moments& m, double x) {
    const double d = std::fabs(x - m.mean());
    const double sd = Sd(m);
    if (sd > 0.0) return d / sd;
    return d == 0.0 ? 0.0 : std::numeric_limits<double>::infinity();
  }

  // Merges mode c with the mode it is least distinguishable from while p >= p_; true if any.
  bool MergeCascade(std::size_t c) {
    bool merged = false;
    while (modes_[c].n() >= 2) {
      std::size_t best = modes_.size();
      double best_p = -1.0;
      for (std::size_t j = 0; j < modes_.size(); ++j) {
        if (j == c || modes_[j].n() < 2) continue;
        const double p = MergeP(modes_[c], modes_[j]);
        if (p > best_p) {
          best_p = p;
          best = j;
        }
      }
      if (best == modes_.size() || best_p < p_) break;
      const std::size_t keep = std::min(c, best);
      const std::size_t drop = std::max(c, best);
      modes_[keep].Merge(modes_[drop]);
      modes_.erase(modes_.begin() + static_cast<std::ptrdiff_t>(drop));
      c = keep;
      merged = true;
    }
    return merged;
  }

  // Welch's p, or -1 when |t| alone proves p < 0.01 for any df (the test's cost is the t cdf; most
  // pairs of a table are far apart, and skipping them changes no decision).
  double MergeP(const Moments& a, const Moments& b) const {
    const double se2 =
        a.variance() / static_cast<double>(a.n()) + b.variance() / static_cast<double>(b.n());
    const double d = std::fabs(a.mean() - b.mean());
    if (p_ >= 0.01 && se2 > 0.0 && d > 63.66 * std::sqrt(se2)) return -1.0;  // t_{0.995, df=1}
    return WelchTTest(a, b).p;
  }

  double z_;
  double p_;
  std::vector<Moments> modes_;  // in creation order; Modes() sorts
  double longest_ = 0.0;        // bookkeeping for Longest(), not part of the paper's rule
};

}  // namespace

std::unique_ptr<ModeLearner> MakePaperLearner(const LearnerOptions& options) {
  return std::make_unique<PaperLearner>(options);
}

}  // namespace a3p::core
