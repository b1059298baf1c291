#include "core/drift.h"

#include <algorithm>

namespace a3p::core {

std::string_view DriftModeName(DriftMode m) {
  switch (m) {
    case DriftMode::kAdapt:
      return "adapt";
    case DriftMode::kDetect:
      return "detect";
    case DriftMode::kOff:
      return "off";
  }
  return "adapt";
}

bool ParseDriftMode(std::string_view name, DriftMode* out) {
  for (DriftMode m : {DriftMode::kAdapt, DriftMode::kDetect, DriftMode::kOff}) {
    if (DriftModeName(m) == name) {
      *out = m;
      return true;
    }
  }
  return false;
}

int ChangeDetector::Observe(double u, const DriftOptions& o) {
  hi_ = std::max(0.0, hi_ + (u - 0.5) - o.k);
  lo_ = std::max(0.0, lo_ + (0.5 - u) - o.k);
  hi_len_ = hi_ > 0.0 ? hi_len_ + 1 : 0;
  lo_len_ = lo_ > 0.0 ? lo_len_ + 1 : 0;
  const int alarm = hi_ > o.h ? 1 : lo_ > o.h ? -1 : 0;
  if (alarm != 0) {
    alarm_len_ = alarm > 0 ? hi_len_ : lo_len_;
    hi_ = lo_ = 0.0;
    hi_len_ = lo_len_ = 0;
  }
  return alarm;
}

void ChangeDetector::Encode(ByteWriter& w) const {
  w.Double(hi_);
  w.Double(lo_);
  w.Int(hi_len_);
  w.Int(lo_len_);
  w.Int(alarm_len_);
}

bool ChangeDetector::Decode(ByteReader& r) {
  return r.Double(&hi_) && r.Double(&lo_) && r.Int(&hi_len_) && r.Int(&lo_len_) &&
         r.Int(&alarm_len_) && hi_ >= 0.0 && lo_ >= 0.0 && hi_len_ >= 0 && lo_len_ >= 0 &&
         alarm_len_ >= 0;
}

}  // namespace a3p::core
