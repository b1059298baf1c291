#include "server/snapshot.h"

#include "core/bytes.h"

namespace a3p::server {
namespace {

constexpr std::int64_t kSnapshotMagic = 0x53505333;  // "3SPS"
constexpr std::int64_t kSnapshotVersion = 1;
}  // namespace

std::string EncodeSnapshot(const TaskState& t) {
  std::string out;
  core::ByteWriter w(&out);
  w.Int(kSnapshotMagic);
  w.Int(kSnapshotVersion);
  w.String(t.table->Encode());
  w.Int(t.applied_upto);
  w.Int(t.log_rows);
  w.Int(static_cast<std::int64_t>(t.episodes.size()));
  for (const auto& [id, acc] : t.episodes) {
    w.String(id);
    const auto& p = acc.pending();
    w.Int(p ? 1 : 0);
    if (p) {
      w.String(p->state);
      w.String(p->approach);
      w.Double(p->duration);
    }
  }
  w.Int(static_cast<std::int64_t>(t.history.points().size()));
  for (const HistoryPoint& h : t.history.points()) {
    w.Int(h.at_ms);
    w.Int(h.outcomes);
    w.Int(h.entries);
  }
  return out;
}

Status DecodeSnapshot(std::string_view bytes, TaskState* t) {
  core::ByteReader r(bytes);
  const Status bad = DataLossError("snapshot of task " + std::to_string(t->id) + " is corrupt");
  std::int64_t magic, version, n;
  std::string table;
  if (!r.Int(&magic) || magic != kSnapshotMagic || !r.Int(&version) ||
      version != kSnapshotVersion || !r.String(&table)) {
    return bad;
  }
  StatusOr<core::Table> decoded = core::Table::Decode(table);
  if (!decoded.ok()) return decoded.status();
  t->table = std::make_unique<core::Table>(std::move(decoded).value());
  if (!r.Int(&t->applied_upto) || !r.Int(&t->log_rows) || !r.Int(&n) || n < 0) return bad;
  t->episodes.clear();
  for (std::int64_t i = 0; i < n; ++i) {
    std::string id;
    std::int64_t has;
    if (!r.String(&id) || !r.Int(&has)) return bad;
    core::EpisodeAccumulator acc;
    if (has != 0) {
      core::Outcome o;
      if (!r.String(&o.state) || !r.String(&o.approach) || !r.Double(&o.duration)) return bad;
      acc.Restore(std::move(o));
    }
    t->episodes.emplace(std::move(id), std::move(acc));
  }
  // Three integers (24 bytes) a point: a count the bytes cannot hold is corrupt, not an
  // allocation to try (found by tests/fuzz/fuzz_snapshot).
  if (!r.Int(&n) || n < 0 || static_cast<std::uint64_t>(n) > r.remaining() / 24) return bad;
  std::vector<HistoryPoint> points(static_cast<std::size_t>(n));
  for (HistoryPoint& h : points) {
    if (!r.Int(&h.at_ms) || !r.Int(&h.outcomes) || !r.Int(&h.entries)) return bad;
  }
  t->history.set_points(std::move(points));
  return r.done() ? OkStatus() : bad;
}

}  // namespace a3p::server
