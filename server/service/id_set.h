// IdSet: the report-id hashes of one task, for idempotency. An open-addressing hash set of
// 64-bit values (linear probing, load <= 0.6): 8 bytes per slot, so ten million ids take about
// 130 MB instead of the ~500 MB of a node-based set.
//
// Thread safety: not safe for concurrent use; the owner serialises access.
#pragma once

#include <cstdint>
#include <vector>

namespace a3p::server {

class IdSet {
 public:
  // Inserts h; false if it was already there.
  bool Insert(std::uint64_t h) {
    if (h == 0) h = 1;  // 0 marks an empty slot
    if ((size_ + 1) * 10 > slots_.size() * 6) Grow();
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t i = Mix(h) & mask;; i = (i + 1) & mask) {
      if (slots_[i] == h) return false;
      if (slots_[i] == 0) {
        slots_[i] = h;
        ++size_;
        return true;
      }
    }
  }
  bool Contains(std::uint64_t h) const {
    if (h == 0) h = 1;
    if (slots_.empty()) return false;
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t i = Mix(h) & mask;; i = (i + 1) & mask) {
      if (slots_[i] == h) return true;
      if (slots_[i] == 0) return false;
    }
  }
  std::size_t size() const { return size_; }
  // Room for n values in all without growing.
  void Reserve(std::size_t n) {
    std::size_t slots = slots_.empty() ? 64 : slots_.size();
    while (n * 10 > slots * 6) slots *= 2;
    if (slots == slots_.size()) return;
    std::vector<std::uint64_t> old;
    old.swap(slots_);
    slots_.assign(slots, 0);
    size_ = 0;
    for (std::uint64_t h : old) {
      if (h != 0) Insert(h);
    }
  }

 private:
  static std::size_t Mix(std::uint64_t h) { return static_cast<std::size_t>(h ^ (h >> 29)); }
  void Grow() { Reserve(size_ + 1); }
  std::vector<std::uint64_t> slots_;
  std::size_t size_ = 0;
};

}  // namespace a3p::server
