#include "server/service/queries.h"

#include <algorithm>

#include "core/explore.h"

namespace a3p::server {
namespace {

// Fewer samples than this behind an approach's figures and it is never settled: its interval
// would be a statement about a handful of durations.
constexpr double kSettleMinSamples = 30.0;

// The approaches of state `s` whose figure at the decision's risk is clearly worse than the
// chosen one's: 95 % intervals apart (core/explore.h, "Settled approaches"). The paper's profile
// settles none: it keeps the paper's rule exactly.
std::vector<std::string> Settled(const core::TaskModel& m, int s, const core::DecisionResult& d,
                                 core::Profile profile) {
  std::vector<std::string> out;
  if (profile == core::Profile::kPaper || d.approach < 0) return out;
  const core::Interval best = d.alternatives[static_cast<std::size_t>(d.approach)].intervals.cvar;
  const auto& approaches = m.states[static_cast<std::size_t>(s)].approaches;
  for (std::size_t i = 0; i < d.alternatives.size(); ++i) {
    const core::FigureIntervals& iv = d.alternatives[i].intervals;
    if (static_cast<int>(i) != d.approach && iv.effective_n >= kSettleMinSamples &&
        iv.cvar.lo > best.hi) {
      out.push_back(approaches[i].name);
    }
  }
  return out;
}

}  // namespace

StatusOr<DecisionAnswer> Decide(Service& service, const std::string& robot, const std::string& task,
                                const DecisionQuery& q) {
  DecisionAnswer d;
  ASSIGN_OR_RETURN(d.model, service.Model(robot, task));
  const int s = d.model.Index(q.state);
  if (s < 0 || d.model.states[static_cast<std::size_t>(s)].approaches.empty()) {
    return NotFoundError("no outcomes reported for state '" + q.state + "'");
  }
  d.state = q.state;
  d.risk = q.risk;
  d.deadline = q.deadline;
  d.result = core::Decide(d.model, s, q.risk, q.deadline, q.policy);
  d.chosen = d.result.approach;
  // Cancelled (the query's budget ran out) before any approach was weighed: nothing to answer.
  if (d.chosen < 0) return UnavailableError("the decision was given up");
  const auto& approaches = d.model.states[static_cast<std::size_t>(s)].approaches;
  if (q.explore) {
    const std::pair<double, double> u = service.Uniforms();
    core::ExploreChoice choice;
    RETURN_IF_ERROR(service.WithTask(robot, task, [&](const TaskState& t) {
      core::ExploreOptions options;
      options.settled = Settled(d.model, s, d.result, t.table->profile());
      choice = core::Explore(
          *t.table, q.state, CandidateApproaches(*t.table, t.definition, q.state),
          approaches[static_cast<std::size_t>(d.chosen)].name, u.first, u.second, options);
      d.settled = std::move(options.settled);
    }));
    d.explored = choice.explored;
    d.why = choice.why;
    const auto it = std::find_if(approaches.begin(), approaches.end(),
                                 [&](const auto& a) { return a.name == choice.approach; });
    if (it != approaches.end()) {
      d.chosen = static_cast<int>(it - approaches.begin());
    } else if (choice.explored) {
      d.untried = choice.approach;
    }
  }
  if (d.untried) return d;  // no outcome modes either
  for (const core::Component& m : approaches[static_cast<std::size_t>(d.chosen)].duration) {
    if (m.outlier) d.outliers.push_back({m.mean, m.sd, 0, m.weight, true, false});
  }
  return d;
}

StatusOr<ExploreAnswer> Explore(Service& service, const std::string& robot, const std::string& task,
                                const ExploreQuery& q) {
  std::optional<std::string> risk_choice;
  std::optional<core::DecisionResult> decided;
  StatusOr<core::TaskModel> model = FailedPreconditionError("not asked");
  int s = -1;
  if (q.greedy == GreedyRule::kRisk) {
    model = service.Model(robot, task);
    s = model.ok() ? model->Index(q.state) : -1;
    if (s >= 0 && !model->states[static_cast<std::size_t>(s)].approaches.empty()) {
      decided = core::Decide(*model, s, *q.risk, std::nullopt, q.policy);
      if (decided->approach < 0) return UnavailableError("the decision was given up");  // cancelled
      risk_choice = model->states[static_cast<std::size_t>(s)]
                        .approaches[static_cast<std::size_t>(decided->approach)]
                        .name;
    }
  }
  const std::pair<double, double> u = q.uniforms ? *q.uniforms : service.Uniforms();
  ExploreAnswer answer;
  answer.state = q.state;
  answer.greedy_rule = q.greedy;
  std::vector<std::string> names = q.approaches;
  auto decide = [&](const core::Table& table, const std::optional<TaskDefinition>& def) {
    if (names.empty()) names = CandidateApproaches(table, def, q.state);
    if (names.empty()) return;
    std::string greedy = names.front();
    if (risk_choice && std::find(names.begin(), names.end(), *risk_choice) != names.end()) {
      greedy = *risk_choice;
    } else if (q.greedy == GreedyRule::kQ) {
      greedy = core::GreedyByQ(table, q.state, names);
    }
    core::ExploreOptions options;
    if (decided) options.settled = Settled(*model, s, *decided, table.profile());
    const core::ExploreChoice choice =
        core::Explore(table, q.state, names, greedy, u.first, u.second, options);
    answer.greedy = greedy;
    answer.approach = choice.approach;
    answer.explored = choice.explored;
    answer.why = choice.why;
    for (const std::string& a : names) {
      answer.urgency.emplace_back(a, core::ExplorationUrgency(table, q.state, a, options));
    }
    answer.settled = std::move(options.settled);
  };
  const Status found =
      service.WithTask(robot, task, [&](const TaskState& t) { decide(*t.table, t.definition); });
  if (!found.ok()) {
    static const core::Table kEmpty(core::Profile::kRobust);
    decide(kEmpty, std::nullopt);
  }
  if (names.empty()) {
    return NotFoundError("no approaches known for state '" + q.state +
                         "': name them with ?approaches=");
  }
  return answer;
}

}  // namespace a3p::server
