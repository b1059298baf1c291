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

namespace {

constexpr const char* kFieldNames[] = {"robot",    "task",       "state", "approach",
                                       "duration", "episode",    "seq",   "report_id",
                                       "at",       "next_state", "end"};

// Other names loggers give the fields (lower case).
struct Alias {
  const char* name;
  int field;
};
constexpr Alias kAliases[] = {
    {"robot_id", 0},   {"robot_name", 0},    {"task_id", 1},         {"task_name", 1},
    {"state_name", 2}, {"approach_name", 3}, {"duration_s", 4},      {"seconds", 4},
    {"secs", 4},       {"elapsed_s", 4},     {"episode_id", 5},      {"run_id", 5},
    {"sequence", 6},   {"step", 6},          {"timestamp", 8},       {"time", 8},
    {"started_at", 8}, {"next", 9},          {"next_state_name", 9}, {"done", 10},
};

std::string Normal(std::string_view s) {
  std::size_t a = 0, b = s.size();
  while (a < b && (s[a] == ' ' || s[a] == '\t')) ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t')) --b;
  std::string out(s.substr(a, b - a));
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

int FieldOf(std::string_view name) {
  for (int f = 0; f < 11; ++f) {
    if (name == kFieldNames[f]) return f;
  }
  return -1;
}

std::string Listed(const std::vector<std::string>& cols) {
  std::string out;
  for (const std::string& c : cols) out += (out.empty() ? "" : ", ") + c;
  return out.empty() ? "nothing" : out;
}

}  // namespace

std::optional<std::string> CsvLayout::ParseMapping(std::string_view text, Mapping* out) {
  out->clear();
  std::size_t at = 0;
  while (at < text.size()) {
    const std::size_t comma = std::min(text.find(',', at), text.size());
    const std::string_view pair = text.substr(at, comma - at);
    const std::size_t eq = pair.find('=');
    if (eq == std::string_view::npos || eq == 0 || eq + 1 == pair.size()) {
      return "'" + std::string(pair) + "' is not FIELD=COLUMN";
    }
    const std::string field = Normal(pair.substr(0, eq));
    if (FieldOf(field) < 0) {
      return "'" + field +
             "' is not a field (robot, task, state, approach, duration, episode, seq, report_id, "
             "at, next_state, end)";
    }
    if (!out->emplace(field, Normal(pair.substr(eq + 1))).second) {
      return "'" + field + "' is mapped twice";
    }
    at = comma + 1;
  }
  return std::nullopt;
}

std::optional<std::string> CsvLayout::Parse(std::string_view header, const Mapping& mapping,
                                            CsvLayout* out) {
  std::vector<std::string> cols;
  if (!SplitCsv(header, &cols)) return "the header has an unterminated quote";
  for (std::string& c : cols) c = Normal(c);
  out->columns_.assign(cols.size(), kIgnored);
  out->ignored_.clear();
  std::vector<int> at(kFields, -1);  // the column of each field
  for (std::size_t i = 0; i < cols.size(); ++i) {
    int f = -1;
    for (const auto& [field, column] : mapping) {
      if (column == cols[i]) f = FieldOf(field);
    }
    if (f < 0 && !mapping.contains(cols[i])) f = FieldOf(cols[i]);
    if (f < 0) {
      for (const Alias& a : kAliases) {
        if (cols[i] == a.name && !mapping.contains(kFieldNames[a.field])) f = a.field;
      }
    }
    if (f < 0) {
      out->ignored_.push_back(cols[i]);
      continue;
    }
    if (at[static_cast<std::size_t>(f)] >= 0) {
      return "the header names " + std::string(kFieldNames[f]) + " twice ('" +
             cols[static_cast<std::size_t>(at[static_cast<std::size_t>(f)])] + "' and '" + cols[i] +
             "'; found: " + Listed(cols) + ")";
    }
    at[static_cast<std::size_t>(f)] = static_cast<int>(i);
    out->columns_[i] = static_cast<Field>(f);
  }
  for (const auto& [field, column] : mapping) {
    if (at[static_cast<std::size_t>(FieldOf(field))] < 0) {
      return "the mapping names column '" + column + "' for " + field +
             ", but the header has no such column (found: " + Listed(cols) + ")";
    }
  }
  for (int f = 0; f < 5; ++f) {
    if (at[static_cast<std::size_t>(f)] < 0) {
      return "the header has no " + std::string(kFieldNames[f]) +
             " column (found: " + Listed(cols) + "); name it " + kFieldNames[f] +
             ", or map it: ?columns=" + kFieldNames[f] + "=COLUMN (a3p import --columns " +
             kFieldNames[f] + "=COLUMN)";
    }
  }
  return std::nullopt;
}

bool CsvLayout::Row(std::string_view line, ImportRow* out, std::string* field, std::string* reason,
                    bool* identified) const {
  *identified = false;
  // One buffer per thread: its strings keep their capacity from row to row (no allocation per
  // field on a million-row import).
  thread_local std::vector<std::string> f;
  if (!SplitCsv(line, &f)) {
    *reason = "unterminated quote";
    return false;
  }
  if (f.size() != columns_.size()) {
    *reason = "expected " + std::to_string(columns_.size()) + " fields, found " +
              std::to_string(f.size());
    return false;
  }
  out->step = StepIn{};
  out->robot.clear();
  out->task.clear();
  out->blank_approach = false;
  auto fail = [&](Field c, std::string why) {
    *field = kFieldNames[c];
    *reason = std::move(why);
    return false;
  };
  auto quoted = [](const std::string& v) { return " (found '" + v.substr(0, 80) + "')"; };
  // Whose row it is, first: a row refused for another field still names its episode.
  for (std::size_t i = 0; i < columns_.size(); ++i) {
    const std::string& v = f[i];
    if (columns_[i] == kRobot || columns_[i] == kTask) {
      if (!ValidId(v)) return fail(columns_[i], std::string(kIdRule) + quoted(v));
      (columns_[i] == kRobot ? out->robot : out->task) = v;
    } else if (columns_[i] == kEpisode && !v.empty()) {
      if (!ValidId(v)) return fail(kEpisode, std::string(kIdRule) + quoted(v));
      out->step.episode = v;
    }
  }
  *identified = true;
  for (std::size_t i = 0; i < columns_.size(); ++i) {
    const std::string& v = f[i];
    switch (columns_[i]) {
      case kRobot:
      case kTask:
      case kEpisode:
        break;  // read above
      case kState:
        if (!ValidId(v)) return fail(kState, std::string(kIdRule) + quoted(v));
        out->step.state = v;
        break;
      case kApproach:
        if (v.empty()) {
          out->blank_approach = true;
        } else if (!ValidId(v)) {
          return fail(kApproach, std::string(kIdRule) + quoted(v));
        } else {
          out->step.approach = v;
        }
        break;
      case kDuration: {
        const std::optional<double> d = ParseNumber(v);
        if (!d) return fail(kDuration, "must be a number of seconds" + quoted(v));
        if (auto why = DurationProblem(*d)) return fail(kDuration, *why + quoted(v));
        out->step.duration = *d;
        break;
      }
      case kSeq: {
        if (v.empty()) break;
        const auto s = ParseNumber(v);
        // Range first: converting a double outside long long's range is undefined.
        if (!s || *s < 0 || *s > kMaxExactInteger || *s != std::floor(*s))
          return fail(kSeq, "must be an integer in [0, 2^53]" + quoted(v));
        out->step.seq = static_cast<std::int64_t>(*s);
        break;
      }
      case kReportId:
        if (v.empty()) break;
        if (!ValidReportId(v))
          return fail(kReportId,
                      "must be 1-128 printable ASCII characters without spaces" + quoted(v));
        out->step.report_id = v;
        break;
      case kAt:
        if (v.empty()) break;
        if (!ValidTimestamp(v)) return fail(kAt, std::string(kTimestampRule) + quoted(v));
        out->step.at = v;
        break;
      case kNextState:
        if (v.empty()) break;
        if (!ValidId(v)) return fail(kNextState, std::string(kIdRule) + quoted(v));
        out->step.next_state = v;
        break;
      case kEnd: {
        const std::string b = Normal(v);
        if (b.empty() || b == "false" || b == "0" || b == "no") break;
        if (b != "true" && b != "1" && b != "yes")
          return fail(kEnd, "must be true or false (1/0, yes/no, or empty)" + quoted(v));
        out->step.end = true;
        break;
      }
      case kIgnored:
        break;
    }
  }
  if (!out->step.approach && !out->step.episode) {
    *field = "approach";
    *reason = out->blank_approach ? "is empty, and the row belongs to no episode (a plain "
                                    "state's time is added to the learning state before it)"
                                  : "is required unless the row belongs to an episode";
    return false;
  }
  if (out->step.end && out->step.next_state) {
    *field = "next_state";
    *reason = "must be empty when end is true";
    return false;
  }
  return true;
}

}  // namespace a3p::server
