// The paper's experiment, in process: a learner fed episodes of a simulated domain, measured
// against the truth and against an oracle.
//
// The behaviour policy is the paper's: greedy on the Q-values (expected time-to-go) with the
// exploration rule of SPEC §2 rule 6. The oracle knows which true mode produced each duration, so
// the proportion, mean and sd of each true mode's own samples are the best any estimator can do
// with the same data; its error is the floor the learner is compared with.
//
// Matching learned modes to true ones (for the errors): true modes in order of probability each
// take the unmatched counted mode nearest in mean (in the true mode's sd); a true mode left with
// none is estimated as probability 0 with the nearest counted mode's mean and sd.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "clients/sim/domain.h"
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

// Squared errors of one pair's estimates, averaged over its true modes.
struct PairError {
  std::string state;
  std::string approach;
  double mse_prob = 0.0;
  double mse_mean = 0.0;
  double mse_sd = 0.0;
};

struct ExperimentResult {
  std::vector<std::pair<std::int64_t, std::int64_t>> entries;  // (episodes, entries) checkpoints
  std::int64_t entries_final = 0;
  // The first checkpoint from which entries equal the domain's true count at every later one.
  std::optional<std::int64_t> episodes_to_converge;
  std::vector<PairError> learned;  // per learning (state, approach) of the domain
  std::vector<PairError> oracle;
  std::unique_ptr<core::Table> table;
};

// The checkpoints at which entries are recorded: every 10 episodes to 1000, then every 1000.
bool IsCheckpoint(std::int64_t episode);

ExperimentResult RunExperiment(const sim::Domain& domain, const ExperimentOptions& options);

// Errors of `table`'s estimates of `domain`'s truth, per pair (counted modes only).
std::vector<PairError> TableErrors(const sim::Domain& domain, const core::Table& table);

// A fixed policy over the domain: approach index per state.
using DomainPolicy = std::vector<int>;

// Q-learning's greedy policy (min Q per state) and A³P's policy at risk r, from a learned table.
DomainPolicy QLearningPolicy(const sim::Domain& domain, const core::Table& table);
DomainPolicy RiskPolicy(const sim::Domain& domain, const core::Table& table, double risk);

struct PolicyRun {
  std::vector<double> totals;         // total task time per episode
  std::int64_t outlier_episodes = 0;  // episodes that hit a true outlier mode
};

// Runs `episodes` episodes of `policy` (no learning) and records what happened.
PolicyRun RunPolicy(const sim::Domain& domain, const DomainPolicy& policy, std::int64_t episodes,
                    std::uint64_t seed);

// The task model of the domain's truth (its modes and transitions), as a learner would ideally
// build it; plain states are not supported here (REQUIRES: every state is a learning state).
core::TaskModel TrueModel(const sim::Domain& domain);

// Whether true mode `mode` of (state, approach) is an outlier mode (SPEC §1).
bool IsTrueOutlier(const sim::ApproachSpec& a, int mode);

}  // namespace a3p::bench
