#include "storage/report_key.h"

#include <bit>
#include <optional>

#include "storage/store.h"

namespace a3p::storage {

namespace {

__extension__ typedef unsigned __int128 U128;

constexpr U128 kFnvOffset =
    (static_cast<U128>(0x6c62272e07bb0142ULL) << 64) | 0x62b821756295c58dULL;
constexpr U128 kFnvPrime = (static_cast<U128>(1) << 88) | 0x13bU;

// FNV-1a (64-bit) over the fields, each ended so that ("ab", "c") and ("a", "bc") differ.
class Fingerprint {
 public:
  void Bytes(std::string_view s) {
    for (const char c : s) Byte(static_cast<unsigned char>(c));
    Byte(0xff);  // never inside UTF-8 text
  }
  void Optional(const std::optional<std::string>& s) {
    Byte(s ? 1 : 0);
    if (s) Bytes(*s);
  }
  void Uint64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) Byte(static_cast<unsigned char>(v >> (8 * i)));
  }
  std::uint32_t Fold() const { return static_cast<std::uint32_t>(h_ ^ (h_ >> 32)); }

 private:
  void Byte(unsigned char c) {
    h_ ^= c;
    h_ *= 0x100000001b3ULL;
  }
  std::uint64_t h_ = 0xcbf29ce484222325ULL;
};

// Writes v's low `bytes` bytes at p, little-endian whatever the machine's order; p past them.
char* PutLe(std::uint64_t v, int bytes, char* p) {
  for (int i = 0; i < bytes; ++i) *p++ = static_cast<char>(v >> (8 * i));
  return p;
}

std::uint64_t GetLe(const char* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= std::uint64_t{static_cast<unsigned char>(p[i])} << (8 * i);
  return v;
}

constexpr std::size_t kEntryBytes = 24;

}  // namespace

ReportKey KeyOfReportId(std::string_view id) {
  U128 h = kFnvOffset;
  for (const char c : id) {
    h ^= static_cast<unsigned char>(c);
    h *= kFnvPrime;
  }
  return {static_cast<std::uint64_t>(h >> 64), static_cast<std::uint64_t>(h)};
}

std::uint32_t OutcomeFingerprint(const LogRow& row) {
  Fingerprint f;
  f.Bytes(row.state);
  f.Optional(row.approach);
  f.Uint64(std::bit_cast<std::uint64_t>(row.duration));
  f.Optional(row.episode);
  f.Optional(row.next_state);
  return f.Fold();
}

ReportEntry EntryOf(const LogRow& row) {
  const std::int64_t s = row.received_ms / 1000;
  return {row.report_key, OutcomeFingerprint(row),
          static_cast<std::uint32_t>(s < 0              ? 0
                                     : s > 0xffffffffLL ? 0xffffffffLL
                                                        : s)};
}

std::string EncodeReportEntries(std::span<const ReportEntry> entries) {
  std::string out;
  EncodeReportEntries(entries, &out);
  return out;
}

void EncodeReportEntries(std::span<const ReportEntry> entries, std::string* out) {
  // Sized once and written in place: a snapshot of a large import encodes millions of entries.
  out->resize(entries.size() * kEntryBytes);
  char* p = out->data();
  for (const ReportEntry& e : entries) {
    p = PutLe(e.key.hi, 8, p);
    p = PutLe(e.key.lo, 8, p);
    p = PutLe(e.outcome, 4, p);
    p = PutLe(e.stamp_s, 4, p);
  }
}

bool DecodeReportEntries(std::string_view bytes, std::vector<ReportEntry>* out) {
  if (bytes.size() % kEntryBytes != 0) return false;
  out->resize(bytes.size() / kEntryBytes);
  const char* p = bytes.data();
  for (ReportEntry& e : *out) {
    e.key = {GetLe(p, 8), GetLe(p + 8, 8)};
    e.outcome = static_cast<std::uint32_t>(GetLe(p + 16, 4));
    e.stamp_s = static_cast<std::uint32_t>(GetLe(p + 20, 4));
    p += kEntryBytes;
  }
  return true;
}

}  // namespace a3p::storage
