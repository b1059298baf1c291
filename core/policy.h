// Choosing approaches at a risk level: the whole-task policy, one decision, the risk curve.
//
// The policy at risk r minimises cvar_r of the time from the current state to the end
// (docs/contract.md §3). CVaR is not time-consistent - the best choice in a later state depends on
// the mixture of what came before - so Bellman's recursion does not give it; the search is over
// whole deterministic policies instead:
//
//   exhaustive           when the policies that differ on reachable states are at most
//                        max_exhaustive (4096), every one is evaluated: exact;
//   coordinate-descent   otherwise: start from the risk-neutral optimum (value iteration on
//                        expected time, exact for r = 1) and change one reachable state's approach
//                        at a time while cvar_r falls; a local optimum, said so in `method`.
//   moment-descent       the same descent on large or cyclic graphs (more than
//                        max_propagated_states reachable, or a cycle among more than
//                        max_cyclic_states), where propagating every candidate's distribution
//                        costs steps x states x components each: candidates are scored by the
//                        Gaussian CVaR of their exact mean and variance (two sparse solves,
//                        ExactMoments), and only the policy found is propagated for its figures.
//                        Cost per round: O(candidates x transitions), not O(steps x ...).
//
// Every search stops early when options.propagation.cancelled() says so (a query's time budget):
// the answer is then incomplete, and the caller that set the predicate discards it.
//
// Ties are broken by expected time, then by approach name order, so answers are deterministic.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/task_model.h"
#include "core/uncertainty.h"

namespace a3p::core {

struct PolicyOptions {
  int max_exhaustive = 4096;
  int max_propagated_states = 64;  // reachable states beyond which moment-descent is used
  int max_cyclic_states = 16;      // ... or a cycle with more reachable states than this
  PropagationOptions propagation;
};

struct PolicyResult {
  Policy policy;  // per state index; -1 for states the policy never reaches
  Distribution distribution;
  RiskFigures figures;
  FigureIntervals intervals;  // 95 %, core/uncertainty.h
  std::string method;         // "exhaustive", "coordinate-descent" or "moment-descent"
};

// The best policy from `from` at risk r; with `first` >= 0, the approach in `from` is fixed to it.
PolicyResult BestPolicy(const TaskModel& model, int from, double risk,
                        std::optional<double> deadline = std::nullopt, int first = -1,
                        const PolicyOptions& options = {});

struct DecisionResult {
  int approach = -1;                       // index into the state's approaches
  std::vector<PolicyResult> alternatives;  // per approach of the state, in its order
};

// For each approach of `state`: that approach now, then the best policy; the best of them.
// REQUIRES: the state has at least one approach.
DecisionResult Decide(const TaskModel& model, int state, double risk,
                      std::optional<double> deadline = std::nullopt,
                      const PolicyOptions& options = {});

struct CurvePoint {
  double risk = 0.0;
  PolicyResult result;
};

struct SwitchPoint {
  double risk = 0.0;  // located to within 1e-3
  Policy from;        // the policy just below `risk`
  Policy to;          // just above
};

struct RiskCurve {
  std::vector<CurvePoint> points;
  std::vector<SwitchPoint> switch_points;
};

// The policy from the start state at r = i / (steps - 1), i = 0..steps-1, and the r where it
// changes, each found by bisection between the grid points around it. A switch and its reversal
// inside one grid interval are not seen: more steps see more. REQUIRES: steps >= 2.
RiskCurve ComputeRiskCurve(const TaskModel& model, int steps,
                           std::optional<double> deadline = std::nullopt,
                           const PolicyOptions& options = {});

}  // namespace a3p::core
