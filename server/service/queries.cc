#include "server/service/queries.h"

#include <algorithm>

#include "core/explore.h"

namespace a3p::server {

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
      choice =
          core::Explore(*t.table, q.state, CandidateApproaches(*t.table, t.definition, q.state),
                        approaches[static_cast<std::size_t>(d.chosen)].name, u.first, u.second);
    }));
    d.explored = choice.explored;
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
  if (q.greedy == GreedyRule::kRisk) {
    StatusOr<core::TaskModel> model = service.Model(robot, task);
    const int s = model.ok() ? model->Index(q.state) : -1;
    if (s >= 0 && !model->states[static_cast<std::size_t>(s)].approaches.empty()) {
      const core::DecisionResult d = core::Decide(*model, s, *q.risk, std::nullopt, q.policy);
      if (d.approach < 0) return UnavailableError("the decision was given up");  // cancelled
      risk_choice = model->states[static_cast<std::size_t>(s)]
                        .approaches[static_cast<std::size_t>(d.approach)]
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
    const core::ExploreChoice choice =
        core::Explore(table, q.state, names, greedy, u.first, u.second);
    answer.greedy = greedy;
    answer.approach = choice.approach;
    answer.explored = choice.explored;
    for (const std::string& a : names) {
      answer.urgency.emplace_back(a, core::ExplorationUrgency(table, q.state, a));
    }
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
