#include "server/json_fields.h"

namespace a3p::server::wire {

int Depth(std::string_view s) {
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

std::optional<Problem> ParseJson(std::string_view body, const Limits& limits, json* out) {
  if (Depth(body) > limits.max_depth) {
    return BadRequest(
        "the JSON body nests deeper than " + std::to_string(limits.max_depth) + " levels",
        {{"", "too deeply nested"}});
  }
  *out = json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (out->is_discarded())
    return BadRequest("the body is not valid JSON", {{"", "not valid JSON"}});
  return std::nullopt;
}

std::string Ptr(const std::string& base, std::string_view key) {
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

}  // namespace a3p::server::wire
