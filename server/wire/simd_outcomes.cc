#include "server/wire/simd_outcomes.h"

#include <simdjson.h>

#include <algorithm>
#include <array>
#include <optional>
#include <string>

#include "server/service/validate.h"

namespace a3p::server::wire {
namespace {

namespace dom = simdjson::dom;

// A body up to this size is read by the thread's own parser, which keeps its buffers (about 15
// bytes per byte of body) for the next request; a larger one, up to kMaxFastBytes, by a parser of
// its own; past that the full parser reads it (a 16 MiB body would cost ~250 MB of tape here).
constexpr std::size_t kKeptParserBytes = 64 << 10;
constexpr std::size_t kMaxFastBytes = 1 << 20;

bool String(dom::element v, bool (*valid)(std::string_view), std::optional<std::string>* out) {
  std::string_view s;
  if (v.get_string().get(s) != simdjson::SUCCESS || !valid(s)) return false;
  out->emplace(s);
  return true;
}

bool Id(dom::element v, std::optional<std::string>* out) {
  return String(
      v, [](std::string_view s) { return ValidId(s); }, out);
}

// One outcome object, as ReadStep (server/wire/wire_parse.cc) reads it outside an episode.
bool Step(dom::element e, StepIn* out) {
  dom::object obj;
  if (e.get_object().get(obj) != simdjson::SUCCESS) return false;
  enum Field { kState, kApproach, kDuration, kReportId, kEpisode, kNextState, kEnd, kAt, kCount };
  static constexpr std::array<std::string_view, kCount> kNames = {
      "state", "approach", "duration", "report_id", "episode", "next_state", "end", "at"};
  bool seen[kCount] = {};
  std::optional<std::string> state;
  std::optional<bool> end;
  for (const dom::key_value_pair kv : obj) {
    const auto f =
        static_cast<Field>(std::find(kNames.begin(), kNames.end(), kv.key) - kNames.begin());
    if (f == kCount) return false;  // not a known field
    if (seen[f]) return false;      // given twice
    seen[f] = true;
    bool ok = false;
    switch (f) {
      case kState:
        ok = Id(kv.value, &state);
        break;
      case kApproach:
        ok = Id(kv.value, &out->approach);
        break;
      case kDuration: {
        // Integers as nlohmann reads them (an int64 or uint64 converted), others as doubles:
        // both correctly rounded, so the same double either way.
        double d = 0.0;
        ok = kv.value.is_number() && kv.value.get_double().get(d) == simdjson::SUCCESS &&
             !DurationProblem(d);
        out->duration = d;
        break;
      }
      case kReportId:
        ok = String(kv.value, ValidReportId, &out->report_id);
        break;
      case kEpisode:
        ok = Id(kv.value, &out->episode);
        break;
      case kNextState:
        ok = Id(kv.value, &out->next_state);
        break;
      case kEnd: {
        bool b = false;
        ok = kv.value.get_bool().get(b) == simdjson::SUCCESS;
        end = b;
        break;
      }
      case kAt:
        ok = String(kv.value, ValidTimestamp, &out->at);
        break;
      case kCount:
        break;
    }
    if (!ok) return false;
  }
  if (!state || !seen[kDuration]) return false;              // required
  if (!out->approach && !out->episode) return false;         // required outside an episode
  if (end.value_or(false) && out->next_state) return false;  // an end goes nowhere
  out->state = std::move(*state);
  out->end = end.value_or(false);
  return true;
}

bool Read(dom::element doc, const Limits& limits, std::vector<StepIn>* out) {
  dom::object top;
  if (doc.get_object().get(top) != simdjson::SUCCESS) return false;
  dom::element list;
  if (top.at_key("outcomes").get(list) != simdjson::SUCCESS) {
    out->resize(1);
    return Step(doc, &(*out)[0]);
  }
  if (top.size() != 1) return false;  // another member beside "outcomes", or it twice
  dom::array items;
  if (list.get_array().get(items) != simdjson::SUCCESS) return false;
  const std::size_t n = items.size();
  if (n == 0 || n > limits.max_batch) return false;
  out->resize(n);
  std::size_t i = 0;
  for (const dom::element e : items) {
    if (!Step(e, &(*out)[i++])) return false;
  }
  return true;
}

}  // namespace

bool FastOutcomes(std::string_view body, const Limits& limits, std::vector<StepIn>* out) {
  out->clear();
  // The batch nests 3 deep: under a lower limit (rare; a single outcome nests 1 deep) the full
  // parser decides.
  if (limits.max_depth < 3 || body.size() > kMaxFastBytes) return false;
  thread_local dom::parser kept(kKeptParserBytes);
  std::optional<dom::parser> own;
  dom::parser* parser = &kept;
  if (body.size() > kKeptParserBytes) parser = &own.emplace();
  dom::element doc;
  if (parser->parse(body.data(), body.size()).get(doc) != simdjson::SUCCESS) return false;
  if (Read(doc, limits, out)) return true;
  out->clear();
  return false;
}

}  // namespace a3p::server::wire
