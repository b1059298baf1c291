// ImportSession: one streamed import (POST /v1/import) into a Ledger (server/service/ledger.h).
// While the body streams in, Add() only stages the validated rows (server/service/import_spool.h):
// nothing any other writer needs is held, however slowly the client sends. Finish() then takes the
// store lock once: it appends the staged rows in one transaction, applying them to a copy of each
// task's memory as they go (server/service/task_state.h: TaskMemory::Clone; a large import's on a
// second thread, a few hundred rows behind), so nothing is read back from the log; commits; and
// swaps the copies in. Other writes wait for that one commit only. A large import's staged rows
// are read back ahead of the inserts, on a third thread (server/service/import_reader.h).
// The rows of an episode must be contiguous and in order: an episode ends where the next row of its
// task names another episode, or at the end of the import (its last row is held back one row to
// mark it so).
//
// Thread safety: one thread drives a session.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "a3p/status.h"
#include "server/service/import_checks.h"
#include "server/service/import_reader.h"
#include "server/service/import_spool.h"
#include "server/service/ledger.h"
#include "server/service/task_state.h"
#include "server/service/types.h"
#include "storage/store.h"

namespace a3p::server {

class ImportSession {
 public:
  // `source`: what rows without a report id are keyed by (server/service/import_checks.h).
  // `claim`: on a node of a cluster, makes each task the import writes this node's (the task's
  // lease), before its first row is staged; the reason when it cannot.
  using Claim = std::function<Status(const std::string& robot, const std::string& task)>;
  ImportSession(Ledger* ledger, std::string source, Claim claim = {});
  ImportSession(const ImportSession&) = delete;
  ImportSession& operator=(const ImportSession&) = delete;
  ~ImportSession();  // an unfinished session leaves nothing behind
  // Checks one parsed row against the rows before it (server/service/import_checks.h) and stages
  // it; a refusal says why it is left out (the caller lists it).
  StatusOr<std::optional<ImportChecks::Refusal>> Add(ImportRow row);
  // A row the caller refused whose robot, task and episode were read (ImportChecks::Rejected);
  // a line it could not read at all (ImportChecks::Unreadable).
  void Rejected(const ImportRow& row) { checks_.Rejected(row); }
  void Unreadable() { checks_.Unreadable(); }
  StatusOr<ImportResult> Finish();

 private:
  struct Task {
    std::int64_t id = 0;
    std::shared_ptr<TaskState> live;  // null for a task this import creates
    // The task's memory with the imported rows applied as they are inserted: swapped in at
    // Finish (after the commit), dropped on Abort.
    std::unique_ptr<TaskState> staged;
    std::optional<storage::LogRow> held;  // the last row of an episode still open
  };
  // The steps of Finish, under the store lock and inside its transaction.
  Status Append(ReadyRow in);
  // Starts fetching what Append will look up for `in` (its report id's slot), if cheaply known.
  void Prefetch(const ReadyRow& in) const;
  StatusOr<Task*> TaskOf(const std::string& robot, const std::string& task);
  IdSet::Found Seen(Task& task, const storage::LogRow& row);
  // Queues the row; every kPendingRows rows, Flush appends them and applies them to the staged
  // memories (Apply: the limits on states and approaches are checked there).
  Status Insert(Task& task, storage::LogRow& row);
  Status Flush();
  Status Apply(Task& task, const storage::LogRow& row);
  // The applier: a thread that applies the flushed chunks in order while this one appends the
  // next (the store's inserts and the learner each take about half of an import's time). It
  // touches only the staged memories' fields that Seen does not (Seen keeps the report ids) and
  // the events; of the Ledger, what ApplyStep uses is safe from any thread (the version counter
  // is atomic, the stats and the history worker's poke have their own mutexes). Finish holds the
  // store lock until it has joined it.
  void StartApplier();
  // Joins it (after the chunks queued, or at once with `cancel`); what it failed with, if it did.
  Status StopApplier(bool cancel = false);
  void SwapIn();

  Ledger* ledger_;
  const Claim claim_;
  std::set<std::pair<std::string, std::string>> claimed_;  // the tasks claim_ made this node's
  const std::pair<std::string, std::string>* last_claimed_ = nullptr;
  ImportChecks checks_;
  ImportSpool spool_;
  std::vector<storage::EventRecord> events_;                   // caused by the staged rows
  std::map<std::pair<std::string, std::string>, Task> tasks_;  // nodes: Task* stay valid
  static constexpr std::size_t kPendingRows = 256;
  std::vector<std::pair<Task*, storage::LogRow>> pending_;
  // Imports smaller than this apply inline: a thread is not worth it for a few thousand rows.
  static constexpr std::int64_t kPipelineRows = 4096;
  static constexpr std::size_t kChunksInFlight = 16;  // bounds the rows held twice in memory
  std::mutex apply_mu_;
  std::condition_variable apply_cv_;
  std::deque<std::vector<std::pair<Task*, storage::LogRow>>> chunks_;  // to apply, in order
  // Applied chunks, emptied, for Flush to fill again: on this VM a fresh page costs ~10 µs, and
  // a new chunk per flush kept touching fresh ones.
  std::vector<std::vector<std::pair<Task*, storage::LogRow>>> spare_;
  bool closing_ = false;
  Status apply_status_;
  std::thread applier_;
  ImportResult result_;
  Task* last_ = nullptr;  // the task of the previous row
  // Staged rows with a report id, by (robot, task): the room each task's id set needs.
  std::map<std::pair<std::string, std::string>, std::int64_t> keyed_;
  std::pair<const std::pair<std::string, std::string>, std::int64_t>* last_count_ = nullptr;
  std::int64_t now_ms_ = 0;
};

}  // namespace a3p::server
