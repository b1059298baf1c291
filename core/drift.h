// ChangeDetector: a sequential test for a change in a pair's duration distribution.
//
// Each new duration x is scored by its position in the distribution the pair has learned so far,
// u = F(x) in [0, 1] (mid-rank for ties). While nothing changes, u is close to uniform whatever
// the shape of the durations - skewed, heavy-tailed, rounded - so one test with bounded
// increments serves every shape. A two-sided CUSUM (Page 1954) on the scores,
//
//   S+ <- max(0, S+ + (u - 1/2) - k)        slower than before
//   S- <- max(0, S- + (1/2 - u) - k)        faster than before
//
// raises an alarm when either exceeds h. With k = 0.1 and h = 10 the in-control average run
// length is 3.6e11 scores (two-sided, Brook-Evans Markov chain; docs/learning.md), 2.2e9 with a
// score bias of 0.02; a shift of one sd (u ~ 0.76 on average) is found after ~60 scores and a
// shift of five sd after ~25. The side's excursion length (scores since it last was 0) is the
// classic estimate of when the change happened: the learner replays those durations into a fresh
// summary.
//
// Thread safety: a value type; not safe for concurrent mutation.
#pragma once

#include <cstdint>
#include <string_view>

#include "core/bytes.h"

namespace a3p::core {

enum class DriftMode {
  kAdapt,   // detect, then learn the new regime from the change on (the default)
  kDetect,  // detect and report, keep learning from everything
  kOff,     // no test
};
std::string_view DriftModeName(DriftMode m);
bool ParseDriftMode(std::string_view name, DriftMode* out);

struct DriftOptions {
  DriftMode mode = DriftMode::kAdapt;
  double k = 0.1;                 // allowance per score
  double h = 10.0;                // alarm threshold
  std::int64_t warmup = 30;       // scores start once the pair has this many durations
  std::int64_t max_replay = 512;  // durations kept for the replay after an alarm, at most
};

class ChangeDetector {
 public:
  // Feeds one score. Returns +1 when the durations became slower, -1 faster, 0 otherwise. After
  // an alarm both sides restart from 0. REQUIRES: 0 <= u <= 1.
  int Observe(double u, const DriftOptions& o);
  // Scores since the alarming side (or, with no alarm, either side) last was 0.
  std::int64_t excursion() const { return hi_len_ > lo_len_ ? hi_len_ : lo_len_; }
  std::int64_t last_alarm_length() const { return alarm_len_; }
  double up() const { return hi_; }
  double down() const { return lo_; }

  void Encode(ByteWriter& w) const;
  bool Decode(ByteReader& r);
  friend bool operator==(const ChangeDetector&, const ChangeDetector&) = default;

 private:
  double hi_ = 0.0;
  double lo_ = 0.0;
  std::int64_t hi_len_ = 0;
  std::int64_t lo_len_ = 0;
  std::int64_t alarm_len_ = 0;
};

}  // namespace a3p::core
