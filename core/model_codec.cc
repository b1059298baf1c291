#include "core/model_codec.h"

#include <cmath>

namespace a3p::core {
namespace {

void EncodeMixture(const std::vector<Component>& mix, ByteWriter& w) {
  w.Int(static_cast<std::int64_t>(mix.size()));
  for (const Component& c : mix) {
    w.Double(c.weight);
    w.Double(c.mean);
    w.Double(c.sd);
    w.Int(c.outlier ? 1 : 0);
  }
}

bool DecodeMixture(ByteReader& r, std::vector<Component>* mix) {
  std::size_t n;
  if (!r.Count(32, &n)) return false;
  mix->assign(n, {});
  double total = 0.0;
  for (Component& c : *mix) {
    std::int64_t outlier;
    if (!r.Double(&c.weight) || !r.Double(&c.mean) || !r.Double(&c.sd) || !r.Int(&outlier)) {
      return false;
    }
    if (!std::isfinite(c.weight) || c.weight < 0.0 || !std::isfinite(c.mean) ||
        !std::isfinite(c.sd) || c.sd < 0.0) {
      return false;
    }
    c.outlier = outlier != 0;
    total += c.weight;
  }
  return mix->empty() || total > 0.0;
}

}  // namespace

void EncodeTaskModel(const TaskModel& m, ByteWriter& w) {
  w.Int(m.start);
  w.Int(static_cast<std::int64_t>(m.states.size()));
  for (const StateModel& s : m.states) {
    w.String(s.name);
    w.Int(static_cast<std::int64_t>(s.approaches.size()));
    for (const ApproachModel& a : s.approaches) {
      w.String(a.name);
      w.Int(a.n);
      w.Int(a.outliers);
      w.Double(a.longest);
      EncodeMixture(a.duration, w);
      EncodeMixture(a.convolved, w);
      w.Int(static_cast<std::int64_t>(a.next.size()));
      for (const auto& [to, p] : a.next) {
        w.Int(to);
        w.Double(p);
      }
    }
  }
}

bool DecodeTaskModel(ByteReader& r, TaskModel* m) {
  std::int64_t start;
  std::size_t states;
  // A model the policy search is run on: at least one state, and a start among them.
  if (!r.Int(&start) || !r.Count(16, &states) || states == 0) return false;
  if (start < 0 || start >= static_cast<std::int64_t>(states)) return false;
  m->start = static_cast<int>(start);
  m->states.assign(states, {});
  for (StateModel& s : m->states) {
    std::size_t approaches;
    if (!r.String(&s.name) || !r.Count(48, &approaches)) return false;
    s.approaches.assign(approaches, {});
    for (ApproachModel& a : s.approaches) {
      std::size_t next;
      if (!r.String(&a.name) || !r.Int(&a.n) || !r.Int(&a.outliers) || !r.Double(&a.longest) ||
          !DecodeMixture(r, &a.duration) || !DecodeMixture(r, &a.convolved) ||
          !r.Count(16, &next) || a.n < 0 || a.outliers < 0 || a.outliers > a.n ||
          std::isnan(a.longest)) {
        return false;
      }
      a.next.assign(next, {});
      for (auto& [to, p] : a.next) {
        std::int64_t index;
        if (!r.Int(&index) || !r.Double(&p)) return false;
        if (index < -1 || index >= static_cast<std::int64_t>(states) || !(p >= 0.0 && p <= 1.0)) {
          return false;
        }
        to = static_cast<int>(index);
      }
    }
  }
  return true;
}

}  // namespace a3p::core
