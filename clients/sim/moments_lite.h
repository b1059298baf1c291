// Welford's running moments, for the simulators' own bookkeeping (the oracle). a3p::sim does not
// link core; this is the same update as core/moments.h, in the few lines it takes.
#pragma once

#include <cmath>
#include <cstdint>

namespace a3p::sim {

class MomentsLite {
 public:
  void Add(double x) {
    ++n_;
    const double d = x - mean_;
    mean_ += d / static_cast<double>(n_);
    m2_ += d * (x - mean_);
  }
  std::int64_t n() const { return n_; }
  double mean() const { return mean_; }
  double sd() const { return n_ < 2 ? 0.0 : std::sqrt(m2_ / static_cast<double>(n_ - 1)); }

 private:
  std::int64_t n_ = 0;
  double mean_ = 0.0, m2_ = 0.0;
};

}  // namespace a3p::sim
