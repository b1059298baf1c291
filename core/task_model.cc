#include "core/task_model.h"

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseLU>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>

namespace a3p::core {
namespace {

// One component of a's and b's weight, mean and variance.
Component Merged(const Component& a, const Component& b) {
  const double w = a.weight + b.weight;
  const double m = (a.weight * a.mean + b.weight * b.mean) / w;
  const double v = (a.weight * (a.sd * a.sd + (a.mean - m) * (a.mean - m)) +
                    b.weight * (b.sd * b.sd + (b.mean - m) * (b.mean - m))) /
                   w;
  return {w, m, std::sqrt(v), a.outlier || b.outlier};
}

// Replaces mix[i] and mix[i + 1] by their merge.
void MergeNeighbours(std::vector<Component>& mix, std::size_t i) {
  mix[i] = Merged(mix[i], mix[i + 1]);
  mix.erase(mix.begin() + static_cast<std::ptrdiff_t>(i + 1));
}

// A merge of neighbours a and b (by moments) ranks by this gap, the smallest first.
double MergeGap(const Component& a, const Component& b) {
  return (b.mean - a.mean) / std::max(a.sd + b.sd, 1e-300) * std::min(a.weight, b.weight);
}

// Merges the adjacent pair of the same outlier flag whose union costs least in Ward's sense
// until at most `cap` remain (or no pair shares a flag). REQUIRES: sorted by mean.
std::vector<Component> Reduced(std::vector<Component> mix, std::size_t cap) {
  while (mix.size() > cap) {
    std::size_t best = mix.size();
    double best_cost = INFINITY;
    for (std::size_t i = 0; i + 1 < mix.size(); ++i) {
      const Component& a = mix[i];
      const Component& b = mix[i + 1];
      if (a.outlier != b.outlier) continue;
      const double d = b.mean - a.mean;
      const double cost = a.weight * b.weight / (a.weight + b.weight) * d * d;
      if (cost < best_cost) {
        best_cost = cost;
        best = i;
      }
    }
    if (best == mix.size()) break;
    MergeNeighbours(mix, best);
  }
  return mix;
}

}  // namespace

// Merges identical components, then closest neighbours (MergeGap) one pair at a time until at
// most `cap` remain. The smallest gap is kept in a heap and the components in a linked list,
// so a mixture of n components costs O(n log n), not O(n^2) (a chain of five states convolves
// 8^5 components); ties go to the leftmost pair, as a scan from the left would.
void CompactMixture(std::vector<Component>& mix, int cap, bool* approximated) {
  if (mix.size() <= 1) return;
  std::sort(mix.begin(), mix.end(), [](const Component& a, const Component& b) {
    if (a.mean != b.mean) return a.mean < b.mean;
    if (a.sd != b.sd) return a.sd < b.sd;
    return a.outlier < b.outlier;
  });
  std::size_t w = 0;
  for (std::size_t i = 1; i < mix.size(); ++i) {
    if (mix[i].mean == mix[w].mean && mix[i].sd == mix[w].sd && mix[i].outlier == mix[w].outlier) {
      mix[w].weight += mix[i].weight;
    } else {
      mix[++w] = mix[i];
    }
  }
  mix.resize(w + 1);
  const std::size_t n = mix.size();
  if (n <= static_cast<std::size_t>(std::max(cap, 1))) return;
  *approximated = true;
  constexpr std::size_t kNone = static_cast<std::size_t>(-1);
  std::vector<std::size_t> next(n), prev(n);
  std::vector<std::uint32_t> version(n, 0);
  std::vector<char> alive(n, 1);
  for (std::size_t i = 0; i < n; ++i) {
    next[i] = i + 1 < n ? i + 1 : kNone;
    prev[i] = i == 0 ? kNone : i - 1;
  }
  struct Candidate {
    double gap;
    std::size_t left;
    std::uint32_t left_version, right_version;
    bool operator>(const Candidate& o) const { return gap != o.gap ? gap > o.gap : left > o.left; }
  };
  std::vector<Candidate> heap;
  heap.reserve(2 * n);
  const auto push = [&](std::size_t l) {
    const std::size_t r = next[l];
    heap.push_back({MergeGap(mix[l], mix[r]), l, version[l], version[r]});
    std::push_heap(heap.begin(), heap.end(), std::greater<>());
  };
  for (std::size_t i = 0; i + 1 < n; ++i) push(i);
  for (std::size_t count = n; count > static_cast<std::size_t>(std::max(cap, 1));) {
    std::pop_heap(heap.begin(), heap.end(), std::greater<>());
    const Candidate c = heap.back();
    heap.pop_back();
    const std::size_t l = c.left, r = next[l];
    if (!alive[l] || version[l] != c.left_version || r == kNone || version[r] != c.right_version)
      continue;  // stale: one side merged since
    mix[l] = Merged(mix[l], mix[r]);
    alive[r] = 0;
    next[l] = next[r];
    if (next[r] != kNone) prev[next[r]] = l;
    ++version[l];
    --count;
    if (prev[l] != kNone) push(prev[l]);
    if (next[l] != kNone) push(l);
  }
  std::size_t out = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (alive[i]) mix[out++] = mix[i];
  }
  mix.resize(out);
}

int TaskModel::Index(const std::string& state) const {
  const auto it =
      std::lower_bound(states.begin(), states.end(), state,
                       [](const StateModel& s, const std::string& n) { return s.name < n; });
  return it != states.end() && it->name == state ? static_cast<int>(it - states.begin()) : -1;
}

StatusOr<TaskModel> ModelFromTable(const Table& table, const std::optional<std::string>& start) {
  if (table.states().empty()) return FailedPreconditionError("the table has no outcomes yet");
  TaskModel model;
  std::map<std::string, int> names;  // every state: reported, or named as a next state
  for (const auto& [state, approaches] : table.states()) {
    names[state] = 0;
    for (const auto& [a, pair] : approaches) {
      for (const auto& [next, count] : pair.next_counts()) {
        if (next != kEnd) names[next] = 0;
      }
    }
  }
  for (auto& [name, index] : names) {
    index = static_cast<int>(model.states.size());
    model.states.push_back({name, {}});
  }
  for (const auto& [state, approaches] : table.states()) {
    StateModel& s = model.states[static_cast<std::size_t>(names[state])];
    for (const auto& [a, pair] : approaches) {
      ApproachModel am{
          a,  pair.learner().Mixture(), {}, pair.learner().Count(), pair.learner().OutlierCount(),
          {}, pair.learner().Longest()};
      std::sort(am.duration.begin(), am.duration.end(),
                [](const Component& x, const Component& y) { return x.mean < y.mean; });
      am.convolved = Reduced(am.duration, kConvolvedComponents);
      for (const auto& [next, p] : pair.next_probabilities()) {
        am.next.emplace_back(next == kEnd ? -1 : names[next], p);
      }
      s.approaches.push_back(std::move(am));
    }
  }
  if (start) {
    model.start = model.Index(*start);
    if (model.start < 0) return NotFoundError("no state '" + *start + "' in the table");
    return model;
  }
  std::int64_t best_n = -1;
  bool best_unnamed = false;
  for (const auto& [state, approaches] : table.states()) {
    std::int64_t n = 0;
    for (const auto& [a, pair] : approaches) n += pair.n();
    const bool unnamed = !table.IsNamedAsNext(state);
    if ((unnamed && !best_unnamed) || (unnamed == best_unnamed && n > best_n)) {
      best_n = n;
      best_unnamed = unnamed;
      model.start = names[state];
    }
  }
  return model;
}

Distribution RemainingTime(const TaskModel& model, const Policy& policy, int from,
                           const PropagationOptions& options) {
  Distribution out;
  const std::size_t n = model.states.size();
  std::vector<std::vector<Component>> here(n), next(n);
  here[static_cast<std::size_t>(from)].push_back({1.0, 0.0, 0.0, false});
  bool in_flight = true;
  for (int step = 0; step < options.max_steps && in_flight; ++step) {
    if (options.Cancelled()) break;  // what is still in flight counts as unfinished
    in_flight = false;
    for (std::size_t s = 0; s < n; ++s) {
      if (here[s].empty()) continue;
      const ApproachModel* chosen = Chosen(model, policy, s);
      if (chosen == nullptr) {
        out.mixture.insert(out.mixture.end(), here[s].begin(), here[s].end());  // ends here
        here[s].clear();
        continue;
      }
      const ApproachModel& a = *chosen;
      // The full mixture only where nothing is added to it: a single point of time so far and a
      // step that ends the task (a one-step answer is exact); elsewhere the reduced one keeps
      // the product of components small.
      bool last = true;
      for (const auto& [to, p] : a.next) last = last && to < 0;
      const std::vector<Component>& durations =
          (here[s].size() > 1 || !last) && !a.convolved.empty() ? a.convolved : a.duration;
      if (&durations != &a.duration && durations.size() < a.duration.size()) {
        out.approximated = true;
      }
      for (const Component& c : here[s]) {
        for (const Component& d : durations) {
          const double var = c.sd * c.sd + d.sd * d.sd;
          for (const auto& [to, p] : a.next) {
            const double w = c.weight * d.weight * p;
            if (w < options.prune_weight) {
              out.pruned += w;
              continue;
            }
            const Component moved{w, c.mean + d.mean, std::sqrt(var), c.outlier || d.outlier};
            if (to < 0) {
              out.mixture.push_back(moved);
            } else {
              next[static_cast<std::size_t>(to)].push_back(moved);
            }
          }
        }
      }
      here[s].clear();
    }
    for (std::size_t s = 0; s < n; ++s) {
      if (next[s].empty()) continue;
      CompactMixture(next[s], options.max_components, &out.approximated);
      in_flight = true;
      std::swap(here[s], next[s]);
      next[s].clear();
    }
  }
  for (const auto& h : here) {
    for (const Component& c : h) out.unfinished += c.weight;
  }
  CompactMixture(out.mixture, options.max_components, &out.approximated);
  return out;
}

StatusOr<TimeMoments> ExactMoments(const TaskModel& model, const Policy& policy, int from) {
  const auto n = static_cast<Eigen::Index>(model.states.size());
  std::vector<Eigen::Triplet<double>> a;          // I - P
  Eigen::VectorXd mu = Eigen::VectorXd::Zero(n);  // E[D] of the chosen approach
  Eigen::VectorXd m2 = Eigen::VectorXd::Zero(n);  // E[D^2]
  std::vector<std::vector<std::pair<Eigen::Index, double>>> next(static_cast<std::size_t>(n));
  for (Eigen::Index s = 0; s < n; ++s) {
    a.emplace_back(s, s, 1.0);
    const ApproachModel* chosen = Chosen(model, policy, static_cast<std::size_t>(s));
    if (chosen == nullptr) continue;
    double w = 0.0;
    for (const Component& c : chosen->duration) w += c.weight;
    for (const Component& c : chosen->duration) {
      mu(s) += c.weight / w * c.mean;
      m2(s) += c.weight / w * (c.sd * c.sd + c.mean * c.mean);
    }
    for (const auto& [to, p] : chosen->next) {
      if (to < 0) continue;
      a.emplace_back(s, to, -p);
      next[static_cast<std::size_t>(s)].emplace_back(to, p);
    }
  }
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(a.begin(), a.end());
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
  lu.compute(A);
  if (lu.info() != Eigen::Success) return FailedPreconditionError("a reachable loop never ends");
  const Eigen::VectorXd e = lu.solve(mu);
  if (lu.info() != Eigen::Success || !e.allFinite())
    return FailedPreconditionError("a reachable loop never ends");
  Eigen::VectorXd pe = Eigen::VectorXd::Zero(n);  // P e
  for (Eigen::Index s = 0; s < n; ++s) {
    for (const auto& [to, p] : next[static_cast<std::size_t>(s)]) pe(s) += p * e(to);
  }
  const Eigen::VectorXd second = lu.solve(m2 + 2.0 * mu.cwiseProduct(pe));
  const double mean = e(from);
  return TimeMoments{mean, std::max(0.0, second(from) - mean * mean)};
}

}  // namespace a3p::core
