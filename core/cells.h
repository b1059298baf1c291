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

// The share of a cell's samples below x: the samples are taken as spread evenly over [lo, mean]
// and over [mean, hi], with the shares of the two pieces that give the cell its exact mean
// ((hi - mean) / (hi - lo) below the mean), so a skewed cell is not read as a flat one; a
// sample equal to x counts one half.
inline double CellShareBelow(const Cell& c, double x) {
  if (x > c.hi) return 1.0;
  if (x < c.lo) return 0.0;
  if (!(c.hi > c.lo)) return 0.5;
  const double m = std::clamp(c.m.mean(), c.lo, c.hi);
  const double low = (c.hi - m) / (c.hi - c.lo);
  if (x < m) return m > c.lo ? low * (x - c.lo) / (m - c.lo) : 0.0;
  return c.hi > m ? low + (1.0 - low) * (x - m) / (c.hi - m) : 1.0;
}

// The mid-rank position of x among the cells' samples, in [0, 1] (CellShareBelow per cell).
inline double CellScore(std::span<const Cell> cells, double x) {
  double below = 0.0;
  double total = 0.0;
  for (const Cell& c : cells) {
    const auto n = static_cast<double>(c.m.n());
    total += n;
    below += n * CellShareBelow(c, x);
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
