// Report keys: what idempotency remembers of a logged outcome that came with a report id.
//
// The key is the report id's 128-bit FNV-1a hash: two ids collide with probability ~n²/2¹²⁹
// (10⁹ ids: ~1.5e-21), where a 64-bit hash collides at ~3e-6 per 10⁷. An entry adds a 32-bit
// fingerprint of the outcome itself, so that an id sent again with a *different* outcome is told
// apart from a resend (docs/api.md, "Idempotency"), and the second it was received, by which
// entries older than the retention window are forgotten (docs/ops.md, "Report ids").
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace a3p::storage {

struct LogRow;

struct ReportKey {
  std::uint64_t hi = 0;
  std::uint64_t lo = 0;
  bool operator==(const ReportKey&) const = default;
};

struct ReportEntry {
  ReportKey key;
  std::uint32_t outcome = 0;  // OutcomeFingerprint of the row first logged with the id
  std::uint32_t stamp_s = 0;  // its received_ms, in seconds since the Unix epoch
  bool operator==(const ReportEntry&) const = default;
};

// FNV-1a, 128-bit (offset basis and prime of the FNV specification), of the id's bytes.
ReportKey KeyOfReportId(std::string_view id);

// A 32-bit hash of what makes an outcome the same outcome: state, approach, duration (its bits),
// episode and next state. Not the report's `at` (a client may stamp each attempt), nor when it was
// received, nor `end` (an import marks the last row of an episode as it finds it, after the row's
// id was looked up).
std::uint32_t OutcomeFingerprint(const LogRow& row);

// The entry of a row that has a report id (its report_key set).
ReportEntry EntryOf(const LogRow& row);

// Entries as stored (24 bytes each, little-endian), and back; false when `bytes` is not a
// whole number of entries.
std::string EncodeReportEntries(std::span<const ReportEntry> entries);
// The same, into *out (its old bytes replaced, its capacity reused).
void EncodeReportEntries(std::span<const ReportEntry> entries, std::string* out);
bool DecodeReportEntries(std::string_view bytes, std::vector<ReportEntry>* out);

}  // namespace a3p::storage
