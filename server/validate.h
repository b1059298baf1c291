// Field checks shared by every way data enters the daemon (JSON bodies, CSV and NDJSON imports,
// query strings): one definition of a valid id, duration, report id and timestamp.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace a3p::server {

// docs/contract.md §1: ^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$
bool ValidId(std::string_view s);
// 1-128 printable ASCII characters, no spaces (UUIDs, "robot7:2024-05-01:17", ...).
bool ValidReportId(std::string_view s);
// RFC 3339 date-time: 2026-12-13T15:04:05Z, fractions and numeric offsets allowed.
bool ValidTimestamp(std::string_view s);
// A duration in seconds: finite, 0 < d <= 1e7. Returns the reason when not.
std::optional<std::string> DurationProblem(double d);
// Parses a whole decimal number (no trailing garbage, finite).
std::optional<double> ParseNumber(std::string_view s);

inline constexpr double kMaxDuration = 1e7;
inline constexpr const char* kIdRule = "must match ^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$";

}  // namespace a3p::server
