#include "a3p/task_machine.h"

#include <chrono>
#include <cstdio>
#include <ctime>
#include <random>

namespace a3p::client {
namespace {

// A refusal of the request's credentials: the outcomes are fine, the token is not.
bool IsCredentials(const Status& s) {
  return s.code() == StatusCode::kUnauthenticated || s.code() == StatusCode::kPermissionDenied;
}

// A refusal of the outcomes' content (400, 409, 413): the daemon never will take them. Anything
// else (no answer, 429, 408, 5xx, credentials) is worth sending again later.
bool IsContent(const Status& s) {
  switch (s.code()) {
    case StatusCode::kInvalidArgument:
    case StatusCode::kOutOfRange:
    case StatusCode::kFailedPrecondition:
    case StatusCode::kAlreadyExists:
    case StatusCode::kNotFound:
      return true;
    default:
      return false;
  }
}

// RFC 3339 (UTC, milliseconds) of a time point: the step's `at`.
std::string Rfc3339(std::chrono::system_clock::time_point t) {
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count();
  const std::time_t secs = static_cast<std::time_t>(ms / 1000);
  std::tm utc{};
  gmtime_r(&secs, &utc);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &utc);
  char out[48];
  std::snprintf(out, sizeof out, "%s.%03dZ", buf, static_cast<int>(ms % 1000));
  return out;
}

}  // namespace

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
    if (e.ok()) {
      credentials_.reset();
      return e->approach;
    }
    if (IsCredentials(e.status())) CredentialsRefused(e.status());
  } else {
    StatusOr<Decision> d = client_->Decide(robot_, task_, name, o.risk);
    if (d.ok()) {
      credentials_.reset();
      return d->approach;
    }
    if (d.status().code() == StatusCode::kNotFound ||
        d.status().code() == StatusCode::kFailedPrecondition)
      return s.default_approach;  // nothing learned yet
    if (IsCredentials(d.status())) CredentialsRefused(d.status());
  }
  *fallback = true;
  return s.default_approach;
}

void TaskMachine::CredentialsRefused(const Status& s) {
  if (!credentials_) {  // once until it works again: loud, not once per step
    std::fprintf(stderr,
                 "a3p: the daemon refused this robot's token (%s): the machine takes its default "
                 "approaches and queues its reports until the token works; give it a robot:%s "
                 "(or admin) token (ClientOptions::token, A3P_TOKEN)\n",
                 s.ToString().c_str(), robot_.c_str());
  }
  credentials_ = s;
}

void TaskMachine::Deliver(Outcome o) {
  queue_.push_back(std::move(o));
  (void)Flush();
}

Status TaskMachine::Flush() {
  // In order: the queue is sent front first, in batches, each resent with the same report ids
  // until acknowledged; what does not get through stays queued.
  while (!queue_.empty()) {
    const std::size_t n = std::min<std::size_t>(queue_.size(), 1000);
    Status s = SendFront(n);
    if (s.ok()) continue;
    if (!IsContent(s)) return s;
    // A content refusal of a batch: find the outcome it is about, one at a time.
    for (std::size_t i = 0; i < n && !queue_.empty(); ++i) {
      if (Status one = SendFront(1); !one.ok() && !IsContent(one)) return one;
    }
  }
  return OkStatus();
}

Status TaskMachine::SendFront(std::size_t n) {
  std::vector<Outcome> batch(queue_.begin(), queue_.begin() + static_cast<std::ptrdiff_t>(n));
  StatusOr<IngestAck> ack = client_->Report(robot_, task_, batch);
  if (ack.ok()) {
    credentials_.reset();
    queue_.erase(queue_.begin(), queue_.begin() + static_cast<std::ptrdiff_t>(n));
    return OkStatus();
  }
  if (IsCredentials(ack.status())) {
    CredentialsRefused(ack.status());  // the outcomes are fine: they wait for a working token
  } else if (IsContent(ack.status()) && n == 1) {
    refused_.push_back({queue_.front(), ack.status()});  // it will never be taken
    queue_.pop_front();
  }
  return ack.status();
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
    const auto started = std::chrono::system_clock::now();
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
    out.at = Rfc3339(started);  // when the robot acted, not when the queue got through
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
