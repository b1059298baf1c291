// TaskMachine: a SMACH-style task state machine whose learning states ask a3pd which approach to
// take (the paper's Fig. 2, StateMachineRL). Build it in code, run it once per episode:
//
//   a3p::client::Client client({.server = "http://127.0.0.1:7433"});
//   a3p::client::TaskMachine nav(&client, "pr2", "corridor");
//   nav.AddLearningState("NAV", {{"tele", NavTele}, {"shared", NavShared}, {"auto", NavAuto}},
//                        {{"done", "TASK"}});
//   nav.AddPlainState("OPEN_DOOR", OpenDoor, {{"done", "TASK"}});
//   nav.AddLearningState("TASK", {{"auto", TurnKnob}, {"tele", TurnKnobTele}}, {{"done", ""}});
//   nav.SetStart("NAV");
//   auto trace = nav.Run({.risk = 0.1});
//
// An approach (or a plain state's action) is a callable returning its outcome label; the label
// picks the transition ("" ends the task). The machine times each step (or takes the duration
// the callable reports, for simulations) and reports it within the episode; the daemon adds the
// plain states' time to the learning state before them (state-delayed rewards).
//
// When the daemon cannot be reached the machine still runs: a learning state takes its default
// approach, and the reports wait in a local queue that is resent, in order and with the same
// report ids (so nothing is counted twice), before the next report that gets through.
//
// Thread safety: one machine per thread (robots run their own).
#pragma once

#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "a3p/client.h"

namespace a3p::client {

struct StepResult {
  std::string outcome = "done";
  std::optional<double> duration;  // seconds; measured with a steady clock when absent
};

using Action = std::function<StepResult()>;

struct RunOptions {
  double risk = 0.0;  // the policy's risk level (0 risk-averse, 1 risk-neutral)
  // Learn: the exploration rule picks (GET .../explore). false (the default): act, the policy's
  // choice at `risk` (GET .../decision); a robot that should act at r pays for no exploration
  // it did not ask for (docs/learning.md, "Exploring").
  bool explore = false;
  bool greedy_q = false;  // greedy on Q-learning's values instead of the policy at `risk`
  // Two uniforms per exploration decision; absent: the daemon draws them.
  std::function<std::pair<double, double>()> uniforms;
  int max_steps = 1000;
};

struct StepRecord {
  std::string state;
  std::optional<std::string> approach;
  std::string outcome;
  double duration = 0.0;
  bool fallback = false;  // no answer to use (daemon away, token refused): the default was taken
  bool queued = false;    // its report waits in the local queue
};

struct Trace {
  std::string episode;
  std::vector<StepRecord> steps;
  double total = 0.0;
};

class TaskMachine {
 public:
  TaskMachine(Client* client, std::string robot, std::string task);

  // A learning state: approaches in order (the first is the default when the daemon is away,
  // unless `default_approach` names another); transitions by outcome label.
  TaskMachine& AddLearningState(const std::string& name,
                                std::vector<std::pair<std::string, Action>> approaches,
                                std::map<std::string, std::string> transitions,
                                std::optional<std::string> default_approach = std::nullopt);
  TaskMachine& AddPlainState(const std::string& name, Action action,
                             std::map<std::string, std::string> transitions);
  TaskMachine& SetStart(const std::string& name);

  // Runs one episode. InvalidArgument for a machine that is not well formed (unknown start or
  // transition target, an outcome label with no transition); transport failures are not errors.
  StatusOr<Trace> Run(const RunOptions& options = {});

  // Reports still waiting for the daemon; Flush() tries to deliver them now. What the daemon
  // refuses is told apart by why: for the credentials (Unauthenticated, PermissionDenied) or
  // its state (Unavailable, ResourceExhausted, DeadlineExceeded) everything stays queued, in
  // order, for the next flush; for an outcome's content, that outcome alone is set aside
  // (refused()) and the rest goes on.
  std::size_t queued() const { return queue_.size(); }
  Status Flush();

  // The daemon's last refusal of the machine's token, while it lasts (it is also told once on
  // stderr, with the fix).
  std::optional<Status> credentials_problem() const { return credentials_; }
  struct Refused {
    Outcome outcome;
    Status reason;
  };
  const std::vector<Refused>& refused() const { return refused_; }

 private:
  struct State {
    bool learning = false;
    std::vector<std::pair<std::string, Action>> approaches;
    Action action;
    std::map<std::string, std::string> transitions;
    std::string default_approach;
  };
  std::string ChooseApproach(const std::string& name, const State& s, const RunOptions& o,
                             bool* fallback);
  void Deliver(Outcome o);
  // Sends the first `n` queued outcomes; what it leaves queued, set aside or acknowledged.
  Status SendFront(std::size_t n);
  void CredentialsRefused(const Status& s);

  Client* client_;
  std::string robot_, task_;
  std::map<std::string, State> states_;
  std::string start_;
  std::deque<Outcome> queue_;
  std::vector<Refused> refused_;
  std::optional<Status> credentials_;
  std::uint64_t episodes_ = 0;
  std::string run_id_;
};

}  // namespace a3p::client
