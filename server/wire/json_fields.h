// Reading JSON request bodies field by field, for the parsers of server/wire/wire.h: a depth check
// before the recursive parser sees the text, and typed field readers that record one error per
// field with its JSON pointer. Internal to the request parsers (wire_parse.cc, token_handlers.cc);
// header-only so nlohmann's templates are compiled only where JSON bodies are read.
#pragma once

#include <algorithm>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/service/validate.h"
#include "server/wire/limits.h"
#include "server/wire/problem.h"

namespace a3p::server::wire {

using nlohmann::json;

// The deepest nesting of a JSON text, counted outside strings.
inline int Depth(std::string_view s) {
  int depth = 0, max = 0;
  bool in_string = false, escaped = false;
  for (char c : s) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '{' || c == '[') {
      max = std::max(max, ++depth);
    } else if (c == '}' || c == ']') {
      --depth;
    }
  }
  return max;
}

inline std::string Ptr(const std::string& base, std::string_view key);

// Parses JSON, refusing an object that names a key twice (nlohmann keeps the last, so
// {"duration":-5,"duration":2} would pass as 2). Discarded when not valid JSON; `*duplicate` is
// the JSON pointer of the first repeated key, empty when none.
inline json ParseUnique(std::string_view text, std::string* duplicate) {
  struct Frame {
    bool array;
    long index = -1;
    std::vector<std::string> keys;  // an object's keys so far: few, a scan beats a set
  };
  std::vector<Frame> frames;
  duplicate->clear();
  auto element = [&] {
    if (!frames.empty() && frames.back().array) ++frames.back().index;
  };
  auto here = [&] {
    std::string at;
    for (std::size_t i = 0; i + 1 < frames.size(); ++i) {
      at = frames[i].array ? at + "/" + std::to_string(frames[i].index)
                           : Ptr(at, frames[i].keys.back());
    }
    return at;
  };
  using E = json::parse_event_t;
  json::parser_callback_t cb = [&](int, E event, json& parsed) {
    switch (event) {
      case E::object_start:
        element();
        frames.push_back({false, -1, {}});
        break;
      case E::array_start:
        element();
        frames.push_back({true, -1, {}});
        break;
      case E::object_end:
      case E::array_end:
        frames.pop_back();
        break;
      case E::key: {
        std::vector<std::string>& keys = frames.back().keys;
        const std::string& k = parsed.get_ref<const std::string&>();
        if (duplicate->empty() && std::find(keys.begin(), keys.end(), k) != keys.end()) {
          *duplicate = Ptr(here(), k);
        }
        keys.push_back(k);
        break;
      }
      case E::value:
        element();
        break;
    }
    return true;
  };
  return json::parse(text, cb, /*allow_exceptions=*/false);
}

inline std::optional<Problem> ParseJson(std::string_view body, const Limits& limits, json* out) {
  if (Depth(body) > limits.max_depth) {
    return BadRequest(
        "the JSON body nests deeper than " + std::to_string(limits.max_depth) + " levels",
        {{"", "too deeply nested"}});
  }
  std::string duplicate;
  *out = ParseUnique(body, &duplicate);
  if (out->is_discarded())
    return BadRequest("the body is not valid JSON", {{"", "not valid JSON"}});
  if (!duplicate.empty())
    return BadRequest(duplicate + " is given more than once",
                      {{duplicate, "is given more than once"}});
  return std::nullopt;
}

inline std::string Ptr(const std::string& base, std::string_view key) {
  std::string out = base + "/";
  for (char c : key) {  // RFC 6901 escaping
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

// Field readers: each records at most one error per field.
class Fields {
 public:
  Fields(const json& obj, std::string base, std::vector<FieldError>* errors)
      : obj_(obj), base_(std::move(base)), errors_(errors) {}

  // Rejects members not in `known` (typos must not pass silently).
  void Only(std::initializer_list<std::string_view> known) {
    for (const auto& [k, v] : obj_.items()) {
      bool ok = false;
      for (std::string_view n : known) ok |= k == n;
      if (!ok) Error(k, "is not a known field");
    }
  }
  std::optional<std::string> Id(std::string_view key, bool required) {
    return String(
        key, required, [](std::string_view s) { return ValidId(s); }, kIdRule);
  }
  std::optional<std::string> String(std::string_view key, bool required,
                                    bool (*valid)(std::string_view), const char* rule) {
    const auto it = obj_.find(key);
    if (it == obj_.end()) {
      if (required) Error(key, "is required");
      return std::nullopt;
    }
    if (!it->is_string()) {
      Error(key, "must be a string");
      return std::nullopt;
    }
    const std::string& s = it->get_ref<const std::string&>();
    if (!valid(s)) {
      Error(key, rule);
      return std::nullopt;
    }
    return s;
  }
  std::optional<double> Duration(std::string_view key) {
    const auto it = obj_.find(key);
    if (it == obj_.end()) {
      Error(key, "is required");
      return std::nullopt;
    }
    if (!it->is_number()) {
      Error(key, "must be a number of seconds");
      return std::nullopt;
    }
    const double d = it->get<double>();
    if (auto why = DurationProblem(d)) {
      Error(key, *why);
      return std::nullopt;
    }
    return d;
  }
  std::optional<bool> Bool(std::string_view key) {
    const auto it = obj_.find(key);
    if (it == obj_.end()) return std::nullopt;
    if (!it->is_boolean()) {
      Error(key, "must be true or false");
      return std::nullopt;
    }
    return it->get<bool>();
  }
  void Error(std::string_view key, std::string message) {
    // The value as given, so the caller sees what was refused (cut at 64 characters).
    if (const auto it = obj_.find(key); it != obj_.end()) {
      const std::string v = it->dump(-1, ' ', false, json::error_handler_t::replace);
      message += " (found " + v.substr(0, 64) + (v.size() > 64 ? "..." : "") + ")";
    }
    errors_->push_back({Ptr(base_, key), std::move(message)});
  }
  const std::string& base() const { return base_; }

 private:
  const json& obj_;
  std::string base_;
  std::vector<FieldError>* errors_;
};

}  // namespace a3p::server::wire
