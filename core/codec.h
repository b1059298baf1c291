// A compact binary encoding of tables, for snapshots: Decode(Encode(t)) equals t bit for bit.
//
// Layout (all integers little-endian int64, doubles as their IEEE-754 bits, strings as length +
// bytes): magic "A3PT", format version, profile, table options, then per state and approach the
// pair's counters, next-state counts, the learner's own state. A reader rejects an unknown version
// or a truncated buffer with DataLoss; it never reads past the end.
#pragma once

#include <string>
#include <string_view>

#include "a3p/status.h"
#include "core/table.h"

namespace a3p::core {

std::string EncodeTable(const Table& table);
StatusOr<Table> DecodeTable(std::string_view bytes);

}  // namespace a3p::core
