// The model queries' handlers: read and check the parameters, ask server/service/queries.h or
// core's policy search, encode. Figures and their meaning: docs/contract.md §3.
#include "server/http/handlers.h"
#include "server/service/queries.h"
#include "server/service/validate.h"
#include "server/wire/query_params.h"
#include "server/wire/wire.h"

namespace a3p::server {
namespace {

constexpr const char* kRiskRule = "must be a number in [0, 1]";
constexpr const char* kDeadlineRule = "must be a number of seconds > 0";

std::optional<double> Deadline(QueryParams& p) {
  return p.Number("deadline", false, 0.0, kMaxDuration * 1e3, true, kDeadlineRule);
}

// The policy search with the request's budget.
core::PolicyOptions Budgeted(const Request& q) {
  core::PolicyOptions o;
  o.propagation.cancelled = q.cancelled;
  return o;
}

// The tail every model query shares: a search given up (its budget ran out, its client left, the
// daemon is stopping) answers 503 and nothing is kept; a failure answers its problem; otherwise
// the answer is encoded.
template <typename T, typename Encode>
void AnswerOrReplyProblem(const Request& q, const StatusOr<T>& answer, Encode encode, Reply& r) {
  if (q.Cancelled()) {
    r.Problem(MakeProblem(http_errors::kUnavailable,
                          "the query ran out of its time budget (a3pd --query-budget), its client "
                          "left, or the daemon is stopping; a smaller question (fewer risk-curve "
                          "steps) or a larger budget answers"));
    r.no_store = true;
    return;
  }
  if (!answer.ok()) return r.Error(answer.status());
  r.body = encode(*answer);
}

}  // namespace

void Handlers::GetDecision(Request& q, Reply& r) {
  QueryParams p(*q.query);
  DecisionQuery query;
  const auto state = p.Id("state", true);
  const auto risk = p.Number("risk", true, 0.0, 1.0, false, kRiskRule);
  query.deadline = Deadline(p);
  query.explore = p.Bool("explore").value_or(false);
  if (auto problem = p.Problems()) return r.Problem(*problem);
  query.state = *state;
  query.risk = *risk;
  r.no_store = query.explore;  // a random draw: never served again
  query.policy = Budgeted(q);
  AnswerOrReplyProblem(q, Decide(*service_, q.ids[0], q.ids[1], query), wire::EncodeDecision, r);
}

void Handlers::GetExplore(Request& q, Reply& r) {
  r.no_store = true;  // a random draw (unless u1, u2 are given): never cached
  QueryParams p(*q.query);
  ExploreQuery query;
  const auto state = p.Id("state", true);
  query.risk = p.Number("risk", false, 0.0, 1.0, false, kRiskRule);
  const auto u1 = p.Number("u1", false, 0.0, 1.0, false, "must be a number in [0, 1)");
  const auto u2 = p.Number("u2", false, 0.0, 1.0, false, "must be a number in [0, 1)");
  const auto greedy = p.Enum("greedy", {"q", "risk"}, "q");
  if (greedy == "risk" && !query.risk) p.Error("risk", "is required with greedy=risk");
  if ((u1 && *u1 >= 1.0) || (u2 && *u2 >= 1.0) || u1.has_value() != u2.has_value()) {
    p.Error("u1", "u1 and u2 go together, each in [0, 1)");
  }
  query.approaches = p.IdList("approaches", limits_.max_approaches);
  if (auto problem = p.Problems()) return r.Problem(*problem);
  query.state = *state;
  query.greedy = *greedy == "risk" ? GreedyRule::kRisk : GreedyRule::kQ;
  if (u1) query.uniforms = std::make_pair(*u1, *u2);
  query.policy = Budgeted(q);
  AnswerOrReplyProblem(q, Explore(*service_, q.ids[0], q.ids[1], query), wire::EncodeExplore, r);
}

void Handlers::GetPolicy(Request& q, Reply& r) {
  QueryParams p(*q.query);
  const auto risk = p.Number("risk", true, 0.0, 1.0, false, kRiskRule);
  const auto deadline = Deadline(p);
  if (auto problem = p.Problems()) return r.Problem(*problem);
  StatusOr<core::TaskModel> model = service_->Model(q.ids[0], q.ids[1]);
  if (!model.ok()) return r.Error(model.status());
  const StatusOr<core::PolicyResult> best =
      core::BestPolicy(*model, model->start, *risk, deadline, -1, Budgeted(q));
  AnswerOrReplyProblem(
      q, best,
      [&](const core::PolicyResult& found) { return wire::EncodePolicy(*model, *risk, found); }, r);
}

void Handlers::GetRiskCurve(Request& q, Reply& r) {
  QueryParams p(*q.query);
  const auto steps = p.Int("steps", 2, 1001);
  const auto deadline = Deadline(p);
  if (auto problem = p.Problems()) return r.Problem(*problem);
  StatusOr<core::TaskModel> model = service_->Model(q.ids[0], q.ids[1]);
  if (!model.ok()) return r.Error(model.status());
  const StatusOr<core::RiskCurve> curve =
      core::ComputeRiskCurve(*model, steps.value_or(21), deadline, Budgeted(q));
  AnswerOrReplyProblem(
      q, curve, [&](const core::RiskCurve& c) { return wire::EncodeRiskCurve(*model, c); }, r);
}

}  // namespace a3p::server
