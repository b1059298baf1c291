// ImportSession: one streamed import (POST /v1/import) into a Service. Rows are appended inside
// one transaction, which holds the writer off until Finish() or Abort(), and applied to a staged
// copy of each task's memory as they come (server/task_state.h: TaskMemory::Clone), so nothing
// is read back from the log; Finish commits, then swaps the staged memories in. The rows of an
// episode must be contiguous and in order: an episode ends where the next row of its task names
// another episode, or at the end of the import (its last row is held back one row to mark it so).
//
// Thread safety: one thread drives a session; it holds the service's store lock for its life.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "a3p/status.h"
#include "server/task_state.h"
#include "server/types.h"
#include "storage/store.h"

namespace a3p::server {

class Service;

class ImportSession {
 public:
  ImportSession(const ImportSession&) = delete;
  ImportSession& operator=(const ImportSession&) = delete;
  ~ImportSession();  // aborts if neither Finish nor Abort was called
  Status Add(ImportRow row);
  StatusOr<ImportResult> Finish();
  void Abort();

 private:
  friend class Service;
  explicit ImportSession(Service* s);
  struct Task {
    std::int64_t id = 0;
    std::shared_ptr<TaskState> live;  // null for a task this import creates
    // The task's memory with the imported rows applied as they are inserted: swapped in at
    // Finish (after the commit), dropped on Abort.
    std::unique_ptr<TaskState> staged;
    std::optional<storage::LogRow> held;  // the last row of an episode still open
  };
  StatusOr<Task*> TaskOf(const std::string& robot, const std::string& task);
  bool Seen(const Task& task, const storage::LogRow& row) const;
  Status Insert(Task& task, storage::LogRow& row);

  Service* service_;
  std::unique_lock<std::mutex> lock_;  // the store
  bool open_ = false;
  std::vector<storage::EventRecord> events_;  // caused by the staged rows
  std::map<std::pair<std::string, std::string>, Task> tasks_;
  ImportResult result_;
  Task* last_ = nullptr;  // the task of the previous row
  std::int64_t now_ms_ = 0;
};

}  // namespace a3p::server
