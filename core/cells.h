// Cell: one fine cluster of a pair's durations (the robust learner's exact summary): the exact
// moments of its samples and their range. The helpers read a sorted run of cells as a
// distribution, without assuming a shape inside a cell beyond "spread over [lo, hi]".
#pragma once

#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

#include "core/bytes.h"
#include "core/moments.h"

namespace a3p::core {

struct Cell {
  Moments m;
  double lo = 0.0;
  double hi = 0.0;

  static Cell Of(double x) { return {Moments::Of(x), x, x}; }
  void Merge(const Cell& o) {
    m.Merge(o.m);
    lo = std::min(lo, o.lo);
    hi = std::max(hi, o.hi);
  }
  friend bool operator==(const Cell&, const Cell&) = default;
};

// The mid-rank position of x among the cells' samples, in [0, 1]: a cell's samples are taken as
// spread evenly over [lo, hi], and a sample equal to x counts one half.
inline double CellScore(std::span<const Cell> cells, double x) {
  double below = 0.0;
  double total = 0.0;
  for (const Cell& c : cells) {
    const auto n = static_cast<double>(c.m.n());
    total += n;
    if (x > c.hi) {
      below += n;
    } else if (x >= c.lo) {
      below += c.hi > c.lo ? n * (x - c.lo) / (c.hi - c.lo) : 0.5 * n;
    }
  }
  return total > 0.0 ? below / total : 0.5;
}

// The k-th largest sample (k >= 1) of cells[0, end), samples spread evenly over each cell's
// range; the smallest sample when there are fewer than k.
inline double KthFromTop(std::span<const Cell> cells, std::int64_t k) {
  std::vector<const Cell*> by_hi;
  for (const Cell& c : cells) by_hi.push_back(&c);
  std::sort(by_hi.begin(), by_hi.end(), [](const Cell* a, const Cell* b) { return a->hi > b->hi; });
  double last = cells.empty() ? 0.0 : cells.front().lo;
  for (const Cell* c : by_hi) {
    const std::int64_t n = c->m.n();
    if (k <= n) {
      return n == 1 ? c->hi
                    : c->hi -
                          (c->hi - c->lo) * static_cast<double>(k - 1) / static_cast<double>(n - 1);
    }
    k -= n;
    last = c->lo;
  }
  return last;
}

inline void EncodeCell(const Cell& c, ByteWriter& w) {
  w.Moments(c.m);
  w.Double(c.lo);
  w.Double(c.hi);
}

inline bool DecodeCell(ByteReader& r, Cell* c) {
  return r.Moments(&c->m) && r.Double(&c->lo) && r.Double(&c->hi) && c->m.n() >= 1 &&
         c->lo <= c->hi;
}

}  // namespace a3p::core
