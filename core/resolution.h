// Resolution: the step at which a logger writes durations (1 s, 0.1 s, 1 ms), found from the data.
//
// Durations logged at a fixed step r differ from each other by multiples of r. The detector keeps
// the largest step of the ladder {1, 2, 5} x 10^k (k = -6..6) that divides every difference from
// the first duration seen, to within 1e-3 of a step; identical durations say nothing, and a
// difference no step divides (continuous clocks) ends the search: resolution 0. Differences, not
// the values, so an offset (a logger counting from 0.5 s) does not matter.
//
// Thread safety: a value type.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "core/bytes.h"

namespace a3p::core {

class ResolutionDetector {
 public:
  void Add(double x) {
    if (!seen_) {
      seen_ = true;
      first_ = x;
      return;
    }
    const double d = std::fabs(x - first_);
    if (d == 0.0 || index_ < 0) return;
    if (index_ == kUnknown) index_ = kSteps - 1;
    while (index_ >= 0 && !Divides(Step(index_), d)) --index_;
  }
  // The detected step, or 0 while unknown (no two different durations yet) or continuous.
  double resolution() const { return index_ >= 0 && index_ != kUnknown ? Step(index_) : 0.0; }

  void Encode(ByteWriter& w) const {
    w.Int(seen_ ? 1 : 0);
    w.Double(first_);
    w.Int(index_);
  }
  bool Decode(ByteReader& r) {
    std::int64_t seen, index;
    if (!r.Int(&seen) || !r.Double(&first_) || !r.Int(&index)) return false;
    if (index < -1 || (index >= kSteps && index != kUnknown)) return false;
    seen_ = seen != 0;
    index_ = static_cast<int>(index);
    return true;
  }
  friend bool operator==(const ResolutionDetector&, const ResolutionDetector&) = default;

 private:
  static constexpr int kSteps = 39;  // 1e-6 .. 5e6
  static constexpr int kUnknown = 1000;
  static double Step(int i) {
    static constexpr std::array<double, 3> kMantissa{1.0, 2.0, 5.0};
    return kMantissa[static_cast<std::size_t>(i % 3)] * std::pow(10.0, i / 3 - 6);
  }
  static bool Divides(double step, double d) {
    const double q = d / step;
    return q >= 0.5 && std::fabs(q - std::round(q)) < 1e-3;
  }

  bool seen_ = false;
  double first_ = 0.0;
  int index_ = kUnknown;
};

}  // namespace a3p::core
