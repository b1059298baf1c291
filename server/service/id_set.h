// IdSet: the report keys of one task's log (storage/report_key.h), for idempotency: whether a
// report id was logged, and with the same outcome. An open-addressing hash set of 24-byte entries
// (linear probing; any table size, a slot picked by multiply-shift; load 0.4 after a rebuild, at
// most 0.6): 40-60 bytes per id remembered.
//
// Retention: with a window of W seconds, an id is remembered at least W seconds after it was
// received, by the newest entry's time (or the clock's, when that is earlier: a clock that was
// ahead and stepped back makes it forget nothing of the present); older ones are forgotten when
// the set would otherwise grow, so its size follows the ids of the last W seconds (at most 1.5
// times as many: a rebuild leaves room for half as many again), not of the whole log
// (docs/ops.md, "Report ids"). W = 0: never forgotten.
//
// Thread safety: not safe for concurrent use; the owner serialises access.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "storage/huge_pages.h"
#include "storage/report_key.h"

namespace a3p::server {

class IdSet {
 public:
  enum class Found {
    kNo,
    kSame,       // the id, with the same outcome
    kDifferent,  // the id, logged with another outcome
  };

  // What the set holds of e's id (kNo when it holds nothing).
  Found Find(const storage::ReportEntry& e) const {
    if (slots_.empty()) return Found::kNo;
    const storage::ReportKey k = Stored(e.key);
    for (std::size_t i = Slot(k);; i = Next(i)) {
      if (slots_[i].key == k) return Compare(slots_[i], e);
      if (Empty(slots_[i])) return Found::kNo;
    }
  }

  // Inserts e unless its id is there; returns what was there (kNo: inserted). `window_s`: the
  // retention window (0: none), applied when the set would grow. `now_s`: the clock; the window
  // ends there at the latest, so that entries stamped in the future (received while the clock
  // was ahead, before it stepped back) do not make the set forget the present's.
  Found Insert(const storage::ReportEntry& e, std::uint32_t window_s = 0,
               std::uint32_t now_s = UINT32_MAX) {
    if ((size_ + 1) * 10 > slots_.size() * 6) {
      if (const Found f = Find(e); f != Found::kNo) return f;
      Rebuild(window_s, std::min(std::max(e.stamp_s, newest_), now_s));
    }
    const storage::ReportKey k = Stored(e.key);
    for (std::size_t i = Slot(k);; i = Next(i)) {
      if (slots_[i].key == k) return Compare(slots_[i], e);
      if (Empty(slots_[i])) {
        slots_[i] = {k, e.outcome, e.stamp_s};
        ++size_;
        newest_ = std::max(newest_, e.stamp_s);
        return Found::kNo;
      }
    }
  }

  // Forgets e's id, if held (backward-shift deletion: the entries after it that could sit in its
  // slot move up, so no probe sequence is cut).
  void Erase(const storage::ReportKey& key) {
    if (slots_.empty()) return;
    const storage::ReportKey k = Stored(key);
    std::size_t i = Slot(k);
    while (!(slots_[i].key == k)) {
      if (Empty(slots_[i])) return;
      i = Next(i);
    }
    for (std::size_t j = Next(i);; j = Next(j)) {
      if (Empty(slots_[j])) break;
      const std::size_t home = Slot(slots_[j].key);
      // j's entry may move to i unless its home lies cyclically in (i, j].
      const bool stays = i <= j ? (home > i && home <= j) : (home > i || home <= j);
      if (stays) continue;
      slots_[i] = slots_[j];
      i = j;
    }
    slots_[i] = {};
    --size_;
  }

  // Asks the processor for the memory a lookup of `key` starts at, so that a batch's lookups
  // overlap their cache misses (an import's: one per row otherwise).
  void Prefetch(const storage::ReportKey& key) const {
    if (!slots_.empty()) __builtin_prefetch(&slots_[Slot(Stored(key))]);
  }

  std::size_t size() const { return size_; }
  std::size_t bytes() const { return slots_.size() * sizeof(storage::ReportEntry); }

  // Room for n entries in all without growing (nothing is forgotten).
  void Reserve(std::size_t n) {
    if (n * 10 > slots_.size() * 6) Rehash(std::max(kMinSlots, n * 10 / 6 + 1), 0);
  }

  // Every entry held, in no particular order.
  template <class F>
  void ForEach(F&& f) const {
    for (const storage::ReportEntry& e : slots_) {
      if (!Empty(e)) f(e);
    }
  }

 private:
  static constexpr std::size_t kMinSlots = 64;
  using Slots = std::vector<storage::ReportEntry, storage::HugePageAllocator<storage::ReportEntry>>;

  static Found Compare(const storage::ReportEntry& held, const storage::ReportEntry& e) {
    return held.outcome == e.outcome ? Found::kSame : Found::kDifferent;
  }
  // The all-zero key marks an empty slot: an id whose key it is is held as {0, 1} (and shares
  // that key with the ids that hash to it: p = 2^-127).
  static storage::ReportKey Stored(storage::ReportKey k) {
    return k == storage::ReportKey{} ? storage::ReportKey{0, 1} : k;
  }
  static bool Empty(const storage::ReportEntry& e) { return e.key == storage::ReportKey{}; }
  // SplitMix64's finaliser (FNV's bits alone cluster), mapped onto [0, slots) by multiply-shift.
  std::size_t Slot(const storage::ReportKey& k) const {
    std::uint64_t h = k.hi ^ k.lo;
    h ^= h >> 30;
    h *= 0xbf58476d1ce4e5b9ULL;
    h ^= h >> 27;
    h *= 0x94d049bb133111ebULL;
    h ^= h >> 31;
    __extension__ typedef unsigned __int128 U128;
    return static_cast<std::size_t>((static_cast<U128>(h) * slots_.size()) >> 64);
  }
  std::size_t Next(std::size_t i) const { return i + 1 == slots_.size() ? 0 : i + 1; }

  // Before growing: forgets the entries older than the window ending at `newest`, then sizes the
  // table so that what is left fills 0.4 of it (the next rebuild is half as many inserts away as
  // there are entries), and never below kMinSlots.
  void Rebuild(std::uint32_t window_s, std::uint32_t newest) {
    const std::uint32_t keep_from = window_s > 0 && newest > window_s ? newest - window_s : 0;
    std::size_t kept = size_;  // with no window, every entry: no pass over the table to count
    if (keep_from > 0) {
      kept = 0;
      ForEach([&](const storage::ReportEntry& e) { kept += e.stamp_s >= keep_from ? 1 : 0; });
    }
    Rehash(std::max(kMinSlots, (kept + 1) * 10 / 4 + 1), keep_from);
  }

  void Rehash(std::size_t slots, std::uint32_t keep_from) {
    Slots old(slots);
    old.swap(slots_);
    size_ = 0;
    for (const storage::ReportEntry& e : old) {
      if (Empty(e) || e.stamp_s < keep_from) continue;
      std::size_t i = Slot(e.key);
      while (!Empty(slots_[i])) i = Next(i);
      slots_[i] = e;
      ++size_;
    }
  }

  Slots slots_;
  std::size_t size_ = 0;
  std::uint32_t newest_ = 0;  // the newest entry's stamp_s
};

}  // namespace a3p::server
