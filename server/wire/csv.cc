#include "server/wire/csv.h"

#include <cmath>

#include "server/service/validate.h"

namespace a3p::server {

bool SplitCsv(std::string_view line, std::vector<std::string>* fields) {
  // Reuses the strings already in `fields`: their buffers outlive the call.
  std::size_t n = 0;
  auto next = [&]() -> std::string& {
    if (n == fields->size()) fields->emplace_back();
    std::string& s = (*fields)[n++];
    s.clear();
    return s;
  };
  std::string* cur = &next();
  bool quoted = false, was_quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          *cur += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        *cur += c;
      }
    } else if (c == '"' && cur->empty() && !was_quoted) {
      quoted = was_quoted = true;
    } else if (c == ',') {
      cur = &next();
      was_quoted = false;
    } else {
      *cur += c;
    }
  }
  fields->resize(n);
  return !quoted;
}

std::optional<std::string> CsvLayout::Parse(std::string_view header, CsvLayout* out) {
  std::vector<std::string> cols;
  if (!SplitCsv(header, &cols)) return "the header has an unterminated quote";
  static const char* kRequired[] = {"robot", "task", "state", "approach", "duration"};
  if (cols.size() < 5) return "the header must start with robot,task,state,approach,duration";
  for (std::size_t i = 0; i < 5; ++i) {
    if (cols[i] != kRequired[i])
      return "the header must start with robot,task,state,approach,duration";
  }
  out->extra_.clear();
  std::vector<bool> seen(4, false);
  for (std::size_t i = 5; i < cols.size(); ++i) {
    Column c;
    if (cols[i] == "episode") {
      c = kEpisode;
    } else if (cols[i] == "seq") {
      c = kSeq;
    } else if (cols[i] == "report_id") {
      c = kReportId;
    } else if (cols[i] == "at") {
      c = kAt;
    } else {
      return "unknown column '" + cols[i] + "' (optional: episode, seq, report_id, at)";
    }
    if (seen[c]) return "column '" + cols[i] + "' is repeated";
    seen[c] = true;
    out->extra_.push_back(c);
  }
  return std::nullopt;
}

bool CsvLayout::Row(std::string_view line, ImportRow* out, std::string* field,
                    std::string* reason) const {
  // One buffer per thread: its strings keep their capacity from row to row (no allocation per
  // field on a million-row import).
  thread_local std::vector<std::string> f;
  if (!SplitCsv(line, &f)) {
    *reason = "unterminated quote";
    return false;
  }
  if (f.size() != 5 + extra_.size()) {
    *reason = "expected " + std::to_string(5 + extra_.size()) + " fields, found " +
              std::to_string(f.size());
    return false;
  }
  static const char* kNames[] = {"robot", "task", "state"};
  for (std::size_t i = 0; i < 3; ++i) {
    if (!ValidId(f[i])) {
      *field = kNames[i];
      *reason = kIdRule;
      return false;
    }
  }
  out->robot = f[0];
  out->task = f[1];
  out->step = StepIn{};
  out->step.state = f[2];
  if (!f[3].empty()) {
    if (!ValidId(f[3])) {
      *field = "approach";
      *reason = kIdRule;
      return false;
    }
    out->step.approach = f[3];
  }
  const std::optional<double> d = ParseNumber(f[4]);
  if (!d) {
    *field = "duration";
    *reason = "must be a number of seconds";
    return false;
  }
  if (auto why = DurationProblem(*d)) {
    *field = "duration";
    *reason = *why;
    return false;
  }
  out->step.duration = *d;
  for (std::size_t k = 0; k < extra_.size(); ++k) {
    const std::string& v = f[5 + k];
    if (v.empty()) continue;
    switch (extra_[k]) {
      case kEpisode:
        if (!ValidId(v)) {
          *field = "episode";
          *reason = kIdRule;
          return false;
        }
        out->step.episode = v;
        break;
      case kSeq: {
        const auto s = ParseNumber(v);
        // Range first: converting a double outside long long's range is undefined.
        if (!s || *s < 0 || *s > kMaxExactInteger || *s != std::floor(*s)) {
          *field = "seq";
          *reason = "must be an integer in [0, 2^53]";
          return false;
        }
        break;
      }
      case kReportId:
        if (!ValidReportId(v)) {
          *field = "report_id";
          *reason = "must be 1-128 printable ASCII characters without spaces";
          return false;
        }
        out->step.report_id = v;
        break;
      case kAt:
        if (!ValidTimestamp(v)) {
          *field = "at";
          *reason = "must be an RFC 3339 date-time";
          return false;
        }
        out->step.at = v;
        break;
    }
  }
  if (!out->step.approach && !out->step.episode) {
    *field = "approach";
    *reason = "is required unless the row belongs to an episode";
    return false;
  }
  return true;
}

}  // namespace a3p::server
