// The model queries' domain logic over a Service's memory: the decision in a state at risk r
// (with the exploration rule on request) and the behaviour choice of a learning robot. No HTTP,
// no JSON: server/http/handlers.h reads the requests, server/wire/wire.h encodes these answers.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "a3p/status.h"
#include "core/policy.h"
#include "server/service/service.h"

namespace a3p::server {

struct DecisionQuery {
  std::string state;
  double risk = 1.0;
  std::optional<double> deadline;
  bool explore = false;        // apply the exploration rule to the risk-optimal approach
  core::PolicyOptions policy;  // the search's options (its budget: propagation.cancelled)
};

struct DecisionAnswer {
  core::TaskModel model;
  std::string state;
  double risk = 0.0;
  std::optional<double> deadline;
  bool explored = false;
  std::string why;                   // when explored: untried, under-sampled or epsilon
  std::vector<std::string> settled;  // with explore: clearly worse at r, not explored for samples
  int chosen = -1;                   // approach index in the state's model
  core::DecisionResult result;
  std::vector<core::ModeInfo> outliers;  // the chosen approach's outlier modes
  // Set when exploration chose an approach the definition names but nobody has tried: the
  // answer says `untried` and has no figures (there is no outcome to draw them from).
  std::optional<std::string> untried;
};

// NotFound for an unknown task or a state without outcomes; FailedPrecondition for a task
// without outcomes.
StatusOr<DecisionAnswer> Decide(Service& service, const std::string& robot, const std::string& task,
                                const DecisionQuery& query);

enum class GreedyRule { kQ, kRisk };

struct ExploreQuery {
  std::string state;
  std::vector<std::string> approaches;  // the candidates in order; empty: the task's own
  GreedyRule greedy = GreedyRule::kQ;
  std::optional<double> risk;                         // REQUIRES: set with GreedyRule::kRisk
  std::optional<std::pair<double, double>> uniforms;  // empty: the service's generator
  core::PolicyOptions policy;
};

struct ExploreAnswer {
  std::string state;
  std::string approach;
  std::string greedy;  // the approach the greedy rule chose
  GreedyRule greedy_rule = GreedyRule::kQ;
  bool explored = false;
  std::string why;  // when explored: untried, under-sampled or epsilon
  std::vector<std::pair<std::string, double>> urgency;  // per candidate, in order
  std::vector<std::string> settled;  // greedy=risk: clearly worse at r (core/explore.h)
};

// An unknown task is an empty table: a robot's first episode needs this answer too. NotFound
// when no candidate approach is known.
StatusOr<ExploreAnswer> Explore(Service& service, const std::string& robot, const std::string& task,
                                const ExploreQuery& query);

}  // namespace a3p::server
