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

}  // namespace a3p::storage
