#include "server/service/snapshot.h"

#include "core/bytes.h"

namespace a3p::server {
namespace {

constexpr std::int64_t kSnapshotMagic = 0x53505333;  // "3SPS"
// 2: the history holds pair modes and policies (server/service/history.h); 3: its points are
// dated by event time with the arrival beside; 5: a point keeps the model its policies are still
// to be searched from, and the history which entries its last policies were for. A snapshot of
// another version is not read: the task is rebuilt from its log (server/service/service_load.cc).
// 6: the header says how far the log was compacted (magic, version, compacted_upto: kept so
// by every later version).
constexpr std::int64_t kSnapshotVersion = 6;
constexpr std::int64_t kFirstWithCompaction = 6;
}  // namespace

std::string EncodeSnapshot(const TaskState& t) {
  std::string out;
  core::ByteWriter w(&out);
  w.Int(kSnapshotMagic);
  w.Int(kSnapshotVersion);
  w.Int(t.compacted_upto);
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
  std::string history;
  t.history.Encode(&history);
  w.String(history);
  return out;
}

Status DecodeSnapshot(std::string_view bytes, TaskState* t) {
  core::ByteReader r(bytes);
  const Status bad = DataLossError("snapshot of task " + std::to_string(t->id) + " is corrupt");
  std::int64_t magic, version, n;
  std::string table;
  if (!r.Int(&magic) || magic != kSnapshotMagic || !r.Int(&version)) return bad;
  if (version != kSnapshotVersion) {
    return FailedPreconditionError("snapshot format " + std::to_string(version) + ", not " +
                                   std::to_string(kSnapshotVersion));
  }
  if (!r.Int(&t->compacted_upto) || t->compacted_upto < 0 || !r.String(&table)) return bad;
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
  std::string history;
  if (!r.String(&history) || !t->history.Decode(history)) return bad;
  return r.done() ? OkStatus() : bad;
}

std::int64_t SnapshotCompactedUpto(std::string_view bytes) {
  core::ByteReader r(bytes);
  std::int64_t magic, version, upto;
  if (!r.Int(&magic) || magic != kSnapshotMagic || !r.Int(&version) ||
      version < kFirstWithCompaction || !r.Int(&upto) || upto < 0)
    return 0;
  return upto;
}

}  // namespace a3p::server
