// The API's handlers: one member per route of server/http/routes.h. By the time one runs, the route
// and its path ids are valid, unknown query parameters refused, and a JSON body read (or, for a
// streamed route, ready to read). Each reads its parameters (server/wire/query_params.h), calls the
// Service or the model queries (server/service/queries.h), and fills the Reply: its answer, or its
// problem. Definitions: handlers.cc (health, listings, tasks, writes), model_handlers.cc
// (decision, explore, policy, risk curve), import_handler.cc (the streamed import),
// dashboard_handlers.cc (history, fleet view, the change stream).
#pragma once

#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <tuple>

#include "core/policy.h"
#include "server/http/exchange.h"
#include "server/http/metrics.h"
#include "server/service/service.h"
#include "server/wire/limits.h"
#include "server/wire/wire.h"

namespace a3p::server {

class Auth;

class Handlers {
 public:
  // `auth` null: a daemon without tokens (the token routes answer 409).
  Handlers(Service* service, Metrics* metrics, const Limits& limits, Auth* auth = nullptr)
      : service_(service), metrics_(metrics), limits_(limits), auth_(auth), run_(RunId()) {}

  void Healthz(Request& q, Reply& r);
  void Readyz(Request& q, Reply& r);
  void MetricsText(Request& q, Reply& r);
  void OpenApi(Request& q, Reply& r);  // the bundled description (schemas/openapi_embed.h)
  void Robots(Request& q, Reply& r);
  void Summary(Request& q, Reply& r);
  void TaskList(Request& q, Reply& r);
  void PutTask(Request& q, Reply& r);
  void GetTask(Request& q, Reply& r);
  void DeleteTask(Request& q, Reply& r);
  void PostOutcomes(Request& q, Reply& r);
  void PostEpisode(Request& q, Reply& r);
  void GetTable(Request& q, Reply& r);
  // Dashboards (server/http/dashboard_handlers.cc).
  void GetHistory(Request& q, Reply& r);
  void GetFleet(Request& q, Reply& r);
  // Searches (and caches) the task's fleet-view policy at `risk` ahead of a request for it
  // (server/http/answer_warmer.h).
  void WarmFleet(const std::string& robot, const std::string& task, double risk,
                 const std::function<bool()>& cancelled);
  void Events(Request& q, Reply& r);
  void GetDecision(Request& q, Reply& r);
  void GetExplore(Request& q, Reply& r);
  void GetPolicy(Request& q, Reply& r);
  void GetRiskCurve(Request& q, Reply& r);
  void Import(Request& q, Reply& r);
  // Tokens (server/http/token_handlers.cc).
  void CreateToken(Request& q, Reply& r);
  void ListTokens(Request& q, Reply& r);
  void RevokeToken(Request& q, Reply& r);
  // Operations (server/http/backup_handler.cc).
  void Backup(Request& q, Reply& r);

 private:
  void Ingest(Request& q, std::vector<StepIn> steps, bool episode, Reply& r);
  // A fleet-wide read on a node of a cluster asked by a client (server/http/cluster_reads.cc).
  // AdoptFor takes the tasks nobody holds (of `robot`, of `task`, or all) within the request's
  // budget, so that they are in this node's part; how many it could not take (0 alone, or when
  // the request came forwarded: its answer is this node's part).
  std::int64_t AdoptFor(Request& q, const std::optional<std::string>& robot,
                        const std::optional<std::string>& task);
  // Asks the other nodes GET `path` `query` and gives each answer to `use` (false: not an answer
  // it can read); who answered. nullopt alone, or forwarded. Reads no budget of the request:
  // it may run beside the node's own part.
  std::optional<wire::ClusterReport> AskOthers(
      Request& q, const std::string& path, const std::multimap<std::string, std::string>& query,
      const std::function<bool(const std::string& body)>& use);
  // True when a cluster's listing may lack tasks (a node did not answer, tasks were not taken,
  // the members are not known yet): an empty one is then no proof that nothing exists.
  static bool Unsure(const std::optional<wire::ClusterReport>& c);
  // The tasks (of `robot`) a fleet-wide read lists: this node's and, on a node of a cluster,
  // every node's whole part as GET `path` answers it under `member`; one per task, in order.
  struct Gathered {
    std::vector<TaskSummary> tasks;
    std::optional<wire::ClusterReport> cluster;
  };
  Gathered GatherTasks(Request& q, const std::optional<std::string>& robot, const std::string& path,
                       const char* member);
  static std::string RunId();
  Service* service_;
  Metrics* metrics_;
  Limits limits_;
  Auth* auth_;
  std::atomic<int> streams_{0};  // open GET /v1/events answers
  // The fleet view's policies by (robot, task, risk), valid while the task's version is the
  // one they were found at: a dashboard asks again at every change of one robot's table, and
  // only that robot's policy is searched again. Bounded: full, it starts over.
  struct FleetPolicy {
    std::uint64_t version = 0;
    core::TaskModel model;
    core::PolicyResult policy;
  };
  std::mutex fleet_mu_;
  std::map<std::tuple<std::string, std::string, double>, FleetPolicy> fleet_cache_;
  // The task's fleet-view policy at `risk`, cached or searched (and cached); none when the task
  // is gone, has no model, or the search was cancelled.
  std::optional<FleetPolicy> FleetPolicyOf(const std::string& robot, const std::string& task,
                                           double risk, const std::function<bool()>& cancelled,
                                           bool search);
  std::string run_;  // this process's run id, in change ids (a restart is seen)
};

}  // namespace a3p::server
