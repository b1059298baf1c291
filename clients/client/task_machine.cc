#include "a3p/task_machine.h"

#include <chrono>
#include <random>

namespace a3p::client {

TaskMachine::TaskMachine(Client* client, std::string robot, std::string task)
    : client_(client), robot_(std::move(robot)), task_(std::move(task)) {
  // Episode ids must not collide with those of an earlier run of the same robot and task.
  std::random_device rd;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%08x", rd());
  run_id_ = buf;
}

TaskMachine& TaskMachine::AddLearningState(const std::string& name,
                                           std::vector<std::pair<std::string, Action>> approaches,
                                           std::map<std::string, std::string> transitions,
                                           std::optional<std::string> default_approach) {
  State s;
  s.learning = true;
  s.default_approach = default_approach
                           ? *default_approach
                           : (approaches.empty() ? std::string() : approaches.front().first);
  s.approaches = std::move(approaches);
  s.transitions = std::move(transitions);
  states_[name] = std::move(s);
  if (start_.empty()) start_ = name;
  return *this;
}

TaskMachine& TaskMachine::AddPlainState(const std::string& name, Action action,
                                        std::map<std::string, std::string> transitions) {
  State s;
  s.action = std::move(action);
  s.transitions = std::move(transitions);
  states_[name] = std::move(s);
  if (start_.empty()) start_ = name;
  return *this;
}

TaskMachine& TaskMachine::SetStart(const std::string& name) {
  start_ = name;
  return *this;
}

std::string TaskMachine::ChooseApproach(const std::string& name, const State& s,
                                        const RunOptions& o, bool* fallback) {
  std::vector<std::string> names;
  for (const auto& [a, fn] : s.approaches) names.push_back(a);
  *fallback = false;
  if (o.explore) {
    std::optional<std::pair<double, double>> u;
    if (o.uniforms) u = o.uniforms();
    StatusOr<ExploreAnswer> e = client_->Explore(
        robot_, task_, name, names, u, o.greedy_q ? std::nullopt : std::optional<double>(o.risk));
    if (e.ok()) return e->approach;
  } else {
    StatusOr<Decision> d = client_->Decide(robot_, task_, name, o.risk);
    if (d.ok()) return d->approach;
    if (d.status().code() == StatusCode::kNotFound)
      return s.default_approach;  // nothing learned yet
  }
  *fallback = true;
  return s.default_approach;
}

void TaskMachine::Deliver(Outcome o) {
  queue_.push_back(std::move(o));
  (void)Flush();
}

Status TaskMachine::Flush() {
  // In order: the queue is sent front first, in batches, each resent with the same report ids
  // until acknowledged; what does not get through stays queued.
  while (!queue_.empty()) {
    std::vector<Outcome> batch(
        queue_.begin(),
        queue_.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(queue_.size(), 1000)));
    StatusOr<IngestAck> ack = client_->Report(robot_, task_, batch);
    if (!ack.ok()) {
      if (ack.status().code() == StatusCode::kUnavailable) return ack.status();
      // The daemon refused the batch: it will never take it; do not block the queue with it.
      queue_.erase(queue_.begin(), queue_.begin() + static_cast<std::ptrdiff_t>(batch.size()));
      return ack.status();
    }
    queue_.erase(queue_.begin(), queue_.begin() + static_cast<std::ptrdiff_t>(batch.size()));
  }
  return OkStatus();
}

StatusOr<Trace> TaskMachine::Run(const RunOptions& o) {
  if (!states_.contains(start_))
    return InvalidArgumentError("the start state '" + start_ + "' is not defined");
  Trace trace;
  trace.episode = "ep-" + run_id_ + "-" + std::to_string(++episodes_);
  std::string name = start_;
  for (int step = 0; step < o.max_steps; ++step) {
    const State& s = states_.at(name);
    StepRecord rec;
    rec.state = name;
    const Action* action = &s.action;
    if (s.learning) {
      const std::string a = ChooseApproach(name, s, o, &rec.fallback);
      for (const auto& [n, fn] : s.approaches) {
        if (n == a) action = &fn;
      }
      rec.approach = a;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const StepResult r = (*action)();
    rec.duration =
        r.duration ? *r.duration
                   : std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rec.outcome = r.outcome;
    const auto next = s.transitions.find(r.outcome);
    if (next == s.transitions.end()) {
      return InvalidArgumentError("state '" + name + "' has no transition for outcome '" +
                                  r.outcome + "'");
    }
    if (!next->second.empty() && !states_.contains(next->second)) {
      return InvalidArgumentError("state '" + name + "' leads to unknown state '" + next->second +
                                  "'");
    }
    const bool end = next->second.empty() || step + 1 == o.max_steps;
    Outcome out;
    out.state = name;
    out.approach = rec.approach;
    out.duration = std::max(rec.duration, 1e-6);  // the daemon's floor (server/service/validate.h)
    out.episode = trace.episode;
    out.report_id = trace.episode + "-" + std::to_string(step);
    out.end = end;
    Deliver(std::move(out));
    rec.queued = !queue_.empty();
    trace.total += rec.duration;
    trace.steps.push_back(std::move(rec));
    if (end) break;
    name = next->second;
  }
  return trace;
}

}  // namespace a3p::client
