// The fast path of ParseOutcomes (server/wire/wire.h) for the bodies robots send: simdjson reads
// the body (30x faster than nlohmann's DOM on a 100-outcome batch, which cost a third of a
// batch's time in the daemon), and the outcomes are read straight from its tape.
//
// It vouches only for bodies it can take whole: every rule of ParseOutcomes holds (the shape,
// known fields, no key given twice, types, ids, durations, the cross-field rules, the batch
// limit), so what it returns is what the full parser would. Anything else — an error of any
// kind, or a shape it does not read — returns false, and the full parser (nlohmann) runs and
// says what is wrong, with its field pointers and messages. Internal to server/wire.
#pragma once

#include <optional>
#include <string_view>
#include <vector>

#include "server/service/types.h"
#include "server/wire/limits.h"
#include "server/wire/problem.h"

namespace a3p::server::wire {

// True, with *out filled, when the body is a valid outcome or {"outcomes": [...]}.
bool FastOutcomes(std::string_view body, const Limits& limits, std::vector<StepIn>* out);

// The full parser alone (ParseOutcomes is FastOutcomes, else this): defined in wire_parse.cc;
// the tests hold the fast path to it.
std::optional<Problem> ReadOutcomes(std::string_view body, const Limits& limits,
                                    std::vector<StepIn>* out);

}  // namespace a3p::server::wire
