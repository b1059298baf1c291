// Report: the paper's experiment measured against the truth of a domain (the output is
// clients/sim/report_output.h: Table II beside the paper's, Fig. 5 and 6, results.json).
//
// Shared by the in-process reproduction (bench/reproduce) and the one over HTTP
// (a3p-corridor --reproduce), so both write the same file from the same measurements. It knows
// the domain and plain numbers only: no learner, no HTTP.
//
// Matching learned modes to true ones: true modes in order of probability each take the unmatched
// counted mode nearest in mean; a true mode left with none is estimated as probability 0 with
// the nearest counted mode's mean and sd. Errors are averaged over the pair's true modes.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "clients/sim/domain.h"
#include "clients/sim/moments_lite.h"

namespace a3p::sim {

struct ModeEstimate {
  double mean = 0.0;
  double sd = 0.0;
  double probability = 0.0;
};

// Squared errors of one pair's estimates, averaged over its true modes.
struct PairError {
  std::string state;
  std::string approach;
  double mse_prob = 0.0;
  double mse_mean = 0.0;
  double mse_sd = 0.0;
};

PairError ErrorsOf(const StateSpec& s, const ApproachSpec& a, const std::vector<ModeEstimate>& est);
// Whether true mode `mode` of an approach is an outlier mode (docs/contract.md §1).
bool IsTrueOutlier(const ApproachSpec& a, int mode);
// The checkpoints at which entries are recorded: every 10 episodes to 1000, then every 1000.
bool IsCheckpoint(std::int64_t episode);

// The oracle: the moments of each true mode's own samples, the best estimates possible.
class Oracle {
 public:
  void Add(int state, int approach, int mode, double duration);
  std::vector<PairError> Errors(const Domain& d) const;

 private:
  std::map<std::tuple<int, int, int>, MomentsLite> m_;
};

// A fixed policy: approach index per state (-1 for plain states).
using DomainPolicy = std::vector<int>;

struct PolicyRun {
  std::vector<double> totals;         // total task time per episode
  std::int64_t outlier_episodes = 0;  // episodes that hit a true outlier mode
};
PolicyRun RunPolicy(const Domain& domain, const DomainPolicy& policy, std::int64_t episodes,
                    std::uint64_t seed);
// The states a policy visits from the start, as {"STATE": "approach"} JSON text.
std::string PolicyText(const Domain& d, const DomainPolicy& p);

// What one learning profile gave over its seeds.
struct ProfileReport {
  std::string name;
  std::int64_t episodes = 0;
  std::vector<std::int64_t> entries_final;                                 // per seed
  std::vector<std::optional<std::int64_t>> converged_at;                   // per seed
  std::vector<std::vector<std::pair<std::int64_t, std::int64_t>>> curves;  // per seed
  std::vector<std::vector<PairError>> learned, oracle;   // per seed, per pair of the domain
  PolicyRun q_learning, risk_averse;                     // pooled over the seeds
  std::map<std::string, int> q_policies, risk_policies;  // policy text -> seeds
};

}  // namespace a3p::sim
