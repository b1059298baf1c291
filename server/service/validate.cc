#include "server/service/validate.h"

#include <charconv>
#include <cmath>

namespace a3p::server {
namespace {

bool Alnum(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
}
bool Digits(std::string_view s, std::size_t at, std::size_t n) {
  if (at + n > s.size()) return false;
  for (std::size_t i = at; i < at + n; ++i) {
    if (s[i] < '0' || s[i] > '9') return false;
  }
  return true;
}
int Num(std::string_view s, std::size_t at, std::size_t n) {
  int v = 0;
  for (std::size_t i = at; i < at + n; ++i) v = v * 10 + (s[i] - '0');
  return v;
}

}  // namespace

bool ValidId(std::string_view s) {
  if (s.empty() || s.size() > 64 || !Alnum(s[0])) return false;
  for (char c : s) {
    if (!Alnum(c) && c != '.' && c != '_' && c != '-') return false;
  }
  return true;
}

bool ValidReportId(std::string_view s) {
  if (s.empty() || s.size() > 128) return false;
  for (char c : s) {
    if (c <= ' ' || c > '~') return false;
  }
  return true;
}

bool ValidTimestamp(std::string_view s) {
  // YYYY-MM-DD(T|t| )HH:MM:SS[.frac][Z|+HH:MM|-HH:MM]; no offset: UTC.
  if (s.size() < 19 || !Digits(s, 0, 4) || s[4] != '-' || !Digits(s, 5, 2) || s[7] != '-' ||
      !Digits(s, 8, 2) || (s[10] != 'T' && s[10] != 't' && s[10] != ' ') || !Digits(s, 11, 2) ||
      s[13] != ':' || !Digits(s, 14, 2) || s[16] != ':' || !Digits(s, 17, 2)) {
    return false;
  }
  const int month = Num(s, 5, 2), day = Num(s, 8, 2), hour = Num(s, 11, 2), minute = Num(s, 14, 2),
            second = Num(s, 17, 2);
  const int year = Num(s, 0, 4);
  static const int kDays[] = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (month < 1 || month > 12 || day < 1 || day > kDays[month - 1] || hour > 23 || minute > 59 ||
      second > 60) {
    return false;
  }
  if (month == 2 && day == 29 && !(year % 4 == 0 && (year % 100 != 0 || year % 400 == 0)))
    return false;
  std::size_t i = 19;
  if (i < s.size() && s[i] == '.') {
    const std::size_t start = ++i;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i;
    if (i == start || i - start > 9) return false;
  }
  if (i == s.size()) return true;  // no offset: UTC (docs/api.md, "Outcomes")
  if (s[i] == 'Z' || s[i] == 'z') return i + 1 == s.size();
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) {
    return i + 6 == s.size() && Digits(s, i + 1, 2) && s[i + 3] == ':' && Digits(s, i + 4, 2) &&
           Num(s, i + 1, 2) <= 23 && Num(s, i + 4, 2) <= 59;
  }
  return false;
}

std::optional<std::int64_t> TimestampMs(std::string_view s) {
  if (!ValidTimestamp(s)) return std::nullopt;
  // Days from 1970-01-01 of a civil date (H. Hinnant's days_from_civil).
  const std::int64_t m = Num(s, 5, 2), d = Num(s, 8, 2);
  const std::int64_t y = Num(s, 0, 4) - (m <= 2 ? 1 : 0);
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const std::int64_t yoe = y - era * 400;
  const std::int64_t doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const std::int64_t days = era * 146097 + yoe * 365 + yoe / 4 - yoe / 100 + doy - 719468;
  std::int64_t ms = ((days * 24 + Num(s, 11, 2)) * 60 + Num(s, 14, 2)) * 60'000 +
                    std::int64_t{Num(s, 17, 2)} * 1000;
  std::size_t i = 19;
  if (i < s.size() && s[i] == '.') {
    std::int64_t frac = 0, digits = 0;
    for (++i; i < s.size() && s[i] >= '0' && s[i] <= '9'; ++i) {
      if (digits++ < 3) frac = frac * 10 + (s[i] - '0');
    }
    for (; digits < 3; ++digits) frac *= 10;
    ms += frac;
  }
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) {
    const std::int64_t offset = (Num(s, i + 1, 2) * 60 + Num(s, i + 4, 2)) * 60'000;
    ms += s[i] == '+' ? -offset : offset;
  }
  return ms;
}

std::optional<std::string> DurationProblem(double d) {
  if (!std::isfinite(d)) return "must be a finite number of seconds";
  if (d < kMinDuration) return "must be >= 1e-6 seconds (1 microsecond)";
  if (d > kMaxDuration) return "must be <= 1e7 seconds";
  return std::nullopt;
}

std::optional<double> ParseNumber(std::string_view s) {
  if (s.empty() || s.size() > 64) return std::nullopt;
  double v = 0.0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v + 0.0;  // -0 + 0 is +0: no answer ever echoes a negative zero
}

}  // namespace a3p::server
