// The paper's experiment, in process: a learner fed episodes of a simulated domain, measured
// against the truth and against an oracle.
//
// The behaviour policy is the paper's: greedy on the Q-values (expected time-to-go) with the
// exploration rule of docs/learning.md. The oracle knows which true mode produced each duration, so
// the proportion, mean and sd of each true mode's own samples are the best any estimator can do
// with the same data; its error is the floor the learner is compared with.
//
// The errors, the oracle and the policy runs are clients/sim/report.h's, shared with the run over
// HTTP (a3p-corridor --reproduce).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "clients/sim/domain.h"
#include "clients/sim/report.h"
#include "clients/sim/sampler.h"
#include "core/explore.h"
#include "core/policy.h"
#include "core/table.h"

namespace a3p::bench {

struct ExperimentOptions {
  core::Profile profile = core::Profile::kRobust;
  std::uint64_t seed = 1;
  std::int64_t episodes = 100000;
  core::TableOptions table;
  core::ExploreOptions explore;
  // Called now and then with the episodes done so far.
  std::function<void(std::int64_t)> progress;
};

struct ExperimentResult {
  std::vector<std::pair<std::int64_t, std::int64_t>> entries;  // (episodes, entries) checkpoints
  std::int64_t entries_final = 0;
  // The first checkpoint from which entries equal the domain's true count at every later one.
  std::optional<std::int64_t> episodes_to_converge;
  std::vector<sim::PairError> learned;  // per learning (state, approach) of the domain
  std::vector<sim::PairError> oracle;
  std::unique_ptr<core::Table> table;
};

ExperimentResult RunExperiment(const sim::Domain& domain, const ExperimentOptions& options);

// Errors of `table`'s estimates of `domain`'s truth, per pair (counted modes only).
std::vector<sim::PairError> TableErrors(const sim::Domain& domain, const core::Table& table);

// Q-learning's greedy policy (min Q per state) and A³P's policy at risk r, from a learned table.
sim::DomainPolicy QLearningPolicy(const sim::Domain& domain, const core::Table& table);
sim::DomainPolicy RiskPolicy(const sim::Domain& domain, const core::Table& table, double risk);

// The task model of the domain's truth (its modes and transitions), as a learner would ideally
// build it; plain states are not supported here (REQUIRES: every state is a learning state).
core::TaskModel TrueModel(const sim::Domain& domain);

}  // namespace a3p::bench
