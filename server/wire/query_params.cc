#include "server/wire/query_params.h"

#include <algorithm>
#include <cctype>

#include "server/service/validate.h"

namespace a3p::server {

const std::string* QueryParams::Find(const char* name) const {
  const auto it = params_.find(name);
  return it == params_.end() ? nullptr : &it->second;
}

void QueryParams::Error(const char* name, std::string message) {
  // The value as given, so the caller sees what was refused (cut at 64 characters).
  if (const std::string* v = Find(name)) {
    message += " (found '" + v->substr(0, 64) + (v->size() > 64 ? "...'" : "'") + ")";
  }
  errors_.push_back({std::string("/query/") + name, std::move(message)});
}

std::optional<std::string> QueryParams::Id(const char* name, bool required) {
  const std::string* v = Find(name);
  if (v == nullptr) {
    if (required) Error(name, "is required");
    return std::nullopt;
  }
  if (!ValidId(*v)) {
    Error(name, kIdRule);
    return std::nullopt;
  }
  return *v;
}

std::optional<double> QueryParams::Number(const char* name, bool required, double lo, double hi,
                                          bool open_lo, const char* rule) {
  const std::string* v = Find(name);
  if (v == nullptr) {
    if (required) Error(name, "is required");
    return std::nullopt;
  }
  const auto x = ParseNumber(*v);
  if (!x || *x < lo || *x > hi || (open_lo && *x == lo)) {
    Error(name, rule);
    return std::nullopt;
  }
  return x;
}

std::optional<int> QueryParams::Int(const char* name, int lo, int hi) {
  const std::string* v = Find(name);
  if (v == nullptr) return std::nullopt;
  const auto x = ParseNumber(*v);
  if (!x || *x < lo || *x > hi || *x != static_cast<double>(static_cast<int>(*x))) {
    Error(name, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return std::nullopt;
  }
  return static_cast<int>(*x);
}

std::optional<bool> QueryParams::Bool(const char* name) {
  const std::string* v = Find(name);
  if (v == nullptr) return std::nullopt;
  // Any case: Python's str(True) is "True".
  std::string lower = *v;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "true" || lower == "1") return true;
  if (lower == "false" || lower == "0") return false;
  Error(name, "must be true, false, 1 or 0");
  return std::nullopt;
}

std::optional<std::string> QueryParams::Enum(const char* name,
                                             std::initializer_list<const char*> values,
                                             const char* fallback) {
  const std::string* v = Find(name);
  if (v == nullptr) return std::string(fallback);
  for (const char* allowed : values) {
    if (*v == allowed) return *v;
  }
  std::string rule = "must be";
  std::size_t i = 0;
  for (const char* allowed : values) {
    rule += (i == 0 ? " " : (i + 1 == values.size() ? " or " : ", ")) + std::string(allowed);
    ++i;
  }
  Error(name, rule);
  return std::nullopt;
}

std::vector<std::string> QueryParams::IdList(const char* name, std::size_t max) {
  std::vector<std::string> names;
  const std::string* list = Find(name);
  if (list == nullptr) return names;
  std::size_t at = 0;
  while (at <= list->size()) {
    const std::size_t comma = std::min(list->find(',', at), list->size());
    const std::string a = list->substr(at, comma - at);
    if (!ValidId(a) || std::find(names.begin(), names.end(), a) != names.end()) {
      Error(name, "must be distinct ids separated by commas");
      return {};
    }
    names.push_back(a);
    at = comma + 1;
  }
  if (names.size() > max) {
    Error(name, "at most " + std::to_string(max) + " approaches");
    return {};
  }
  return names;
}

std::optional<Problem> QueryParams::Problems() const {
  if (errors_.empty()) return std::nullopt;
  return BadRequest(errors_.size() == 1 ? errors_[0].pointer + " " + errors_[0].message
                                        : "invalid query parameters",
                    errors_);
}

}  // namespace a3p::server
