// Where a task lives on a node of a cluster: server/service/service.h (Place, AdoptUnheld).
#include <chrono>
#include <cstddef>
#include <string>

#include "server/service/service.h"

namespace a3p::server {

StatusOr<std::optional<std::string>> Service::Place(const std::string& robot,
                                                    const std::string& task, bool create) {
  if (!own_) return std::optional<std::string>();
  if (const std::shared_ptr<TaskState> t = ledger_.Find(robot, task); t && own_->EpochOf(t->id)) {
    return std::optional<std::string>();
  }
  if (std::optional<std::string> url = own_->KnownElsewhere(robot, task)) return url;
  std::lock_guard<std::mutex> l(ledger_.mu());
  return PlaceLocked(robot, task, create);
}

StatusOr<std::optional<std::string>> Service::PlaceLocked(const std::string& robot,
                                                          const std::string& task, bool create) {
  const std::optional<std::string> here;
  std::shared_ptr<TaskState> t = ledger_.Find(robot, task);
  if (t && own_->EpochOf(t->id)) return here;  // taken by a request that came first
  ASSIGN_OR_RETURN(std::optional<storage::TaskRecord> rec, ledger_.store().FindTask(robot, task));
  if (t && (!rec || rec->id != t->id)) {  // deleted (and perhaps made again) by another node
    own_->Forget(t->id);
    t->retired = true;
    ledger_.Remove(robot, task);
  }
  if (!rec) {
    if (!create) return here;  // it is nowhere: answered here, not found
    RETURN_IF_ERROR(ledger_.FindOrCreate(robot, task).status());
    ASSIGN_OR_RETURN(rec, ledger_.store().FindTask(robot, task));
    if (!rec) return UnavailableError("task " + robot + "/" + task + " was deleted meanwhile");
  }
  const auto asked = std::chrono::steady_clock::now();
  ASSIGN_OR_RETURN(const storage::Lease lease, own_->Take(rec->id, robot, task));
  if (lease.owner != own_->node()) {
    if (lease.expires_in_ms <= 0) {
      return UnavailableError("the lease of task " + robot + "/" + task +
                              " is changing hands; ask again");
    }
    return std::optional<std::string>(lease.url);
  }
  // This node's now, at a new epoch: its memory is what the log says now, whoever wrote it. The
  // epoch first: the load's own derived writes are fenced by it.
  own_->Loaded(rec->id, lease.epoch);
  if (Status s = LoadTask(*rec, /*rebuild=*/false); !s.ok()) {
    own_->Forget(rec->id);
    return s;
  }
  own_->CountTakeTime(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - asked).count());
  return here;
}

Status Service::ElsewhereNow(const std::string& robot, const std::string& task,
                             const std::string& url) {
  return UnavailableError("task " + robot + "/" + task +
                          " is held by another node of the cluster (" + url +
                          ") since this request arrived; send it again");
}

std::size_t Service::AdoptUnheld(const std::optional<std::string>& robot,
                                 const std::optional<std::string>& task,
                                 const std::function<bool()>& cancelled) {
  if (!own_) return 0;
  const Ownership::View view = own_->Cluster();
  if (!view.known) return 0;
  std::size_t left = 0;
  bool spent = false;
  for (const auto& [r, t] : view.map->map.unheld) {
    if ((robot && r != *robot) || (task && t != *task)) continue;
    spent = spent || (cancelled && cancelled());
    // Past the budget, or a task that fails to load (said in its own requests): the next read
    // tries again.
    if (spent || !Place(r, t, /*create=*/false).ok()) ++left;
  }
  return left;
}

}  // namespace a3p::server
