// Field checks shared by every way data enters the daemon (JSON bodies, CSV and NDJSON imports,
// query strings): one definition of a valid id, duration, report id and timestamp.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace a3p::server {

// docs/contract.md §1: ^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$
bool ValidId(std::string_view s);
// 1-128 printable ASCII characters, no spaces (UUIDs, "robot7:2024-05-01:17", ...).
bool ValidReportId(std::string_view s);
// RFC 3339 date-time: 2026-12-13T15:04:05Z, fractions and numeric offsets allowed; a space for
// the T, and no offset at all (2026-12-13 15:04:05, as many loggers write): read as UTC.
bool ValidTimestamp(std::string_view s);
// A valid timestamp as Unix milliseconds (fractions below a millisecond dropped, a leap second
// read as the next second's start); nullopt when it is not valid.
std::optional<std::int64_t> TimestampMs(std::string_view s);
// A duration in seconds: finite, 1e-6 <= d <= 1e7 (a microsecond is below any logger's
// resolution; smaller values are clock glitches or denormals). Returns the reason when not.
std::optional<std::string> DurationProblem(double d);
// Parses a whole decimal number (no trailing garbage, finite; -0 is read as 0).
std::optional<double> ParseNumber(std::string_view s);

inline constexpr double kMinDuration = 1e-6;
inline constexpr double kMaxDuration = 1e7;
// The largest integer a double holds exactly: the range of sequence numbers.
inline constexpr double kMaxExactInteger = 9007199254740992.0;  // 2^53
inline constexpr const char* kIdRule = "must match ^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$";
inline constexpr const char* kTimestampRule =
    "must be a date-time like 2026-12-01T09:00:01Z (RFC 3339; without an offset it is read as "
    "UTC)";

}  // namespace a3p::server
