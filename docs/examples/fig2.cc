// The paper's Fig. 2 with the a3p client library: a task state machine whose navigation state
// has three approaches, learned by a3pd. Built with the project (target fig2_example); run it
// against a daemon: build/bin/fig2_example http://127.0.0.1:7433
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "a3p/task_machine.h"

namespace {

// Each approach does the work and says how it ended; the machine times it.
a3p::client::StepResult NavTele() {
  std::this_thread::sleep_for(std::chrono::milliseconds(12));
  return {"NAV_COMPLETE", std::nullopt};
}
a3p::client::StepResult NavShared() {
  std::this_thread::sleep_for(std::chrono::milliseconds(8));
  return {"NAV_COMPLETE", std::nullopt};
}
a3p::client::StepResult NavAuto() {
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return {"NAV_COMPLETE", std::nullopt};
}
a3p::client::StepResult Report() {
  return {"done", std::nullopt};
}  // a plain state: its time goes to NAV

}  // namespace

int main(int argc, char** argv) {
  a3p::client::ClientOptions options;
  if (argc > 1) options.server = argv[1];
  if (const char* token = std::getenv("A3P_TOKEN")) options.token = token;  // a robot:pr2 token
  a3p::client::Client client(options);

  a3p::client::TaskMachine sm_top(&client, "pr2", "fig2");
  sm_top.AddLearningState("START_NAV",
                          {{"NavTele", NavTele}, {"NavShared", NavShared}, {"NavAuto", NavAuto}},
                          {{"NAV_COMPLETE", "REPORT"}, {"NAV_FAIL", ""}});
  sm_top.AddPlainState("REPORT", Report, {{"done", ""}});
  sm_top.SetStart("START_NAV");

  for (int episode = 0; episode < 20; ++episode) {
    a3p::client::RunOptions run;
    run.risk = 0.1;      // mostly risk-averse
    run.explore = true;  // learning: the exploration rule may try the other approaches
    const auto trace = sm_top.Run(run);
    if (!trace.ok()) {
      std::fprintf(stderr, "%s\n", trace.status().ToString().c_str());
      return 1;
    }
    std::printf("episode %d: %s via %s in %.3f s%s\n", episode, trace->steps[0].state.c_str(),
                trace->steps[0].approach->c_str(), trace->total,
                trace->steps[0].fallback ? " (daemon unreachable: default approach)" : "");
  }
  return sm_top.Flush().ok() ? 0 : 1;
}
