#include "storage/store.h"

namespace a3p::storage {

Status Store::Atomically(const std::function<Status()>& body) {
  RETURN_IF_ERROR(Savepoint());
  if (Status s = body(); !s.ok()) {
    RollbackToSavepoint();
    return s;
  }
  return ReleaseSavepoint();
}

Status Store::DeleteTask(std::int64_t task_id) {
  return Atomically([&]() -> Status {
    for (Rows r :
         {Rows::kOutcomes, Rows::kSnapshot, Rows::kReportKeys, Rows::kEvents, Rows::kTask}) {
      RETURN_IF_ERROR(DeleteRows(r, task_id));
    }
    return OkStatus();
  });
}

Status Store::PutSnapshot(const SnapshotRecord& snapshot, std::span<const ReportEntry> report_keys,
                          bool replace_keys) {
  return Atomically([&]() -> Status {
    RETURN_IF_ERROR(WriteSnapshotRow(snapshot));
    if (replace_keys) RETURN_IF_ERROR(DeleteRows(Rows::kReportKeys, snapshot.task_id));
    if (report_keys.empty()) return OkStatus();
    return AppendReportKeys(snapshot.task_id, report_keys);
  });
}

Status Store::ClearDerived(std::int64_t task_id) {
  return Atomically([&]() -> Status {
    for (Rows r : {Rows::kSnapshot, Rows::kReportKeys}) RETURN_IF_ERROR(DeleteRows(r, task_id));
    return DeleteEventsAfter(task_id, -1);  // definitions are not derived: no replay makes them
  });
}

StatusOr<std::int64_t> Store::CountTasks(const std::string& robot) {
  ASSIGN_OR_RETURN(const std::vector<TaskRecord> all, Tasks());
  std::int64_t n = 0;
  for (const TaskRecord& t : all) n += t.robot == robot ? 1 : 0;
  return n;
}

namespace {
Status NoLeases() {
  return FailedPreconditionError("task leases (a cluster) need PostgreSQL, not a SQLite file");
}
}  // namespace

StatusOr<Lease> Store::TakeLease(std::int64_t, const std::string&, const std::string&,
                                 std::int64_t) {
  return NoLeases();
}
StatusOr<std::vector<std::pair<std::int64_t, std::int64_t>>> Store::RenewLeases(
    const std::string&, std::span<const std::pair<std::int64_t, std::int64_t>>, std::int64_t) {
  return NoLeases();
}
StatusOr<std::vector<std::int64_t>> Store::LostLeases(
    const std::string&, std::span<const std::pair<std::int64_t, std::int64_t>>) {
  return NoLeases();
}
Status Store::ReleaseLeases(const std::string&,
                            std::span<const std::pair<std::int64_t, std::int64_t>>) {
  return NoLeases();
}
StatusOr<LeaseMap> Store::MapLeases() { return NoLeases(); }
Status Store::Announce(std::span<const std::string>) { return NoLeases(); }
StatusOr<std::vector<std::string>> Store::Announcements(std::chrono::milliseconds) {
  return NoLeases();
}

}  // namespace a3p::storage
