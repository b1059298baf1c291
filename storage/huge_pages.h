// Memory in transparent huge pages, for large arrays that are read at random (an IdSet's table,
// server/service/id_set.h) and SQLite's page cache (storage/sqlite_page_cache.h). An allocation of
// 2 MiB or more is mapped on its own, aligned to 2 MiB and advised as transparent huge pages
// (madvise MADV_HUGEPAGE: the kernel's "madvise" mode, Debian's default), so that a lookup in a
// table of tens of MB does not miss the TLB and the table's first touch faults once per 2 MiB, not
// once per 4 KiB: on the 2-core VM of docs/ops.md, "Performance", a 4 KiB fault costs ~10 µs, and
// an import's id sets took thousands of them. Smaller allocations, and a kernel that declines the
// advice, get ordinary pages.
//
// Thread safety: stateless; as std::allocator.
#pragma once

#include <sys/mman.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>

namespace a3p::storage {

inline constexpr std::size_t kHugePage = std::size_t{2} << 20;

// `bytes` (a multiple of kHugePage) of zeroed memory, aligned to kHugePage and advised as huge
// pages; freed with munmap. Throws std::bad_alloc when there is none.
inline void* MapHugePages(std::size_t bytes) {
  // Mapped with a huge page's room to spare, then cut to the aligned part: the kernel backs
  // only aligned 2 MiB ranges with huge pages.
  void* raw = ::mmap(nullptr, bytes + kHugePage, PROT_READ | PROT_WRITE,
                     MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED) throw std::bad_alloc();
  const auto start = reinterpret_cast<std::uintptr_t>(raw);
  const std::uintptr_t aligned = (start + kHugePage - 1) & ~(kHugePage - 1);
  if (aligned > start) ::munmap(raw, aligned - start);
  if (const std::size_t tail = start + kHugePage - aligned; tail > 0) {
    ::munmap(reinterpret_cast<void*>(aligned + bytes), tail);
  }
  (void)::madvise(reinterpret_cast<void*>(aligned), bytes, MADV_HUGEPAGE);  // advice only
  return reinterpret_cast<void*>(aligned);
}

template <class T>
class HugePageAllocator {
 public:
  using value_type = T;

  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}  // NOLINT: rebinding is implicit

  T* allocate(std::size_t n) {
    if (n > (SIZE_MAX - 2 * kHugePage) / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = Rounded(n);
    if (bytes < kHugePage) return std::allocator<T>().allocate(n);
    return static_cast<T*>(MapHugePages(bytes));
  }

  void deallocate(T* p, std::size_t n) noexcept {
    const std::size_t bytes = Rounded(n);
    if (bytes < kHugePage) return std::allocator<T>().deallocate(p, n);
    ::munmap(p, bytes);
  }

  template <class U>
  bool operator==(const HugePageAllocator<U>&) const noexcept {
    return true;
  }

 private:
  // A large allocation's length: whole huge pages (a small one's is n * sizeof(T), below one).
  static std::size_t Rounded(std::size_t n) {
    const std::size_t bytes = n * sizeof(T);
    return bytes < kHugePage ? bytes : (bytes + kHugePage - 1) & ~(kHugePage - 1);
  }
};

}  // namespace a3p::storage
