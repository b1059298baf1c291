// a3p decision, explore, policy and risk-curve: what to do at risk r, and how the figures move
// with r (docs/api.md, "Deciding").
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "a3p/command_line.h"
#include "clients/tools/cli_command.h"
#include "clients/tools/cli_print.h"

namespace a3p::tools {
namespace {

using nlohmann::json;

struct DecideArgs {
  TaskArgs task;
  std::string state;
  double risk = 1.0;
  std::optional<double> deadline;
  bool explore = false;
};

int Decision(Context& ctx, const DecideArgs& a) {
  std::string q =
      a.task.Path("/decision") + "?state=" + client::UrlEncode(a.state) + "&risk=" + Num(a.risk);
  if (a.deadline) q += "&deadline=" + Num(*a.deadline);
  if (a.explore) q += "&explore=true";
  return SendAndPrint(ctx, "GET", q, [&](const std::string& body) {
    const json d = json::parse(body);
    std::printf("in %s at r = %g: %s%s%s\n", a.state.c_str(), a.risk,
                d.value("approach", "").c_str(), d.value("explored", false) ? " (explored)" : "",
                d.value("untried", false) ? ", untried: no figures yet" : "");
    if (!d.value("untried", false)) {
      std::printf("  ");
      PrintFigures(d);
    }
    for (const json& alt : d.value("alternatives", json::array())) {
      std::printf("  %-10s ", alt.value("approach", "").c_str());
      PrintFigures(alt);
    }
  });
}

struct ExploreArgs {
  TaskArgs task;
  std::string state, approaches;
  std::optional<double> risk;
};

int Explore(Context& ctx, const ExploreArgs& a) {
  std::string q = a.task.Path("/explore") + "?state=" + client::UrlEncode(a.state);
  if (!a.approaches.empty()) q += "&approaches=" + client::UrlEncode(a.approaches);
  if (a.risk) q += "&greedy=risk&risk=" + Num(*a.risk);
  return SendAndPrint(ctx, "GET", q, [&](const std::string& body) {
    const json e = json::parse(body);
    std::printf("in %s: %s (greedy %s%s)\n", a.state.c_str(), e.value("approach", "").c_str(),
                e.value("greedy", "").c_str(), e.value("explored", false) ? ", explored" : "");
  });
}

struct PolicyArgs {
  TaskArgs task;
  double risk = 1.0;
  std::optional<double> deadline;
};

int Policy(Context& ctx, const PolicyArgs& a) {
  std::string q = a.task.Path("/policy") + "?risk=" + Num(a.risk);
  if (a.deadline) q += "&deadline=" + Num(*a.deadline);
  return SendAndPrint(ctx, "GET", q, [&](const std::string& body) {
    const json p = json::parse(body);
    std::printf("policy at r = %g from %s (%s): %s\n  ", a.risk, p.value("start", "").c_str(),
                p.value("method", "").c_str(), PolicyText(p["policy"]).c_str());
    PrintFigures(p);
  });
}

struct CurveArgs {
  TaskArgs task;
  int steps = 21;
  std::optional<double> deadline;
};

int Curve(Context& ctx, const CurveArgs& a) {
  std::string q = a.task.Path("/risk-curve") + "?steps=" + std::to_string(a.steps);
  if (a.deadline) q += "&deadline=" + Num(*a.deadline);
  return SendAndPrint(ctx, "GET", q, [&](const std::string& body) {
    const json rc = json::parse(body);
    std::printf("  %6s %10s %10s %8s%s  policy\n", "risk", "expected", "CVaR", "P(out)",
                a.deadline ? " P(on time)" : "");
    bool beyond = false;
    for (const json& pt : rc["points"]) {
      const bool extrapolated = pt.value("extrapolated", false);
      beyond = beyond || extrapolated;
      std::printf("  %6.3f %10.2f %9.2f%s %8.4f", pt.value("risk", 0.0),
                  pt.value("expected_time", 0.0), pt.value("cvar", 0.0), extrapolated ? "*" : " ",
                  pt.value("outlier_probability", 0.0));
      if (a.deadline) std::printf(" %10.4f", pt.value("deadline_probability", 0.0));
      std::printf("  %s\n", PolicyText(pt["policy"]).c_str());
    }
    if (beyond) std::printf("  * extrapolated: the model's tail beyond the longest seen\n");
    for (const json& sw : rc["switch_points"]) {
      std::printf("switch at r = %.3f: {%s} -> {%s}\n", sw.value("risk", 0.0),
                  PolicyText(sw["from"]).c_str(), PolicyText(sw["to"]).c_str());
    }
  });
}

CLI::Option* AddRisk(CLI::App* cmd, double* risk) {
  return cmd->add_option("--risk", *risk, "risk level in [0, 1]")->check(CLI::Range(0.0, 1.0));
}

}  // namespace

void AddDecideCommands(Commands& c) {
  auto d = std::make_shared<DecideArgs>();
  CLI::App* cmd = c.Add(nullptr, "decision", "the approach to take in a state at risk r",
                        [d](Context& ctx) { return Decision(ctx, *d); });
  AddTaskFlags(cmd, &d->task);
  cmd->add_option("--state", d->state, "the state")->required();
  AddRisk(cmd, &d->risk)->required();
  cmd->add_option("--deadline", d->deadline, "seconds; adds P(on time)")->check(a3p::Positive());
  cmd->add_flag("--explore", d->explore, "apply the exploration rule");

  auto e = std::make_shared<ExploreArgs>();
  cmd = c.Add(nullptr, "explore", "what a learning robot should run in a state",
              [e](Context& ctx) { return Explore(ctx, *e); });
  AddTaskFlags(cmd, &e->task);
  cmd->add_option("--state", e->state, "the state")->required();
  cmd->add_option("--approaches", e->approaches, "candidates in order, comma-separated");
  cmd->add_option("--risk", e->risk, "greedy by the policy at this risk (default: least Q)")
      ->check(CLI::Range(0.0, 1.0));

  auto p = std::make_shared<PolicyArgs>();
  cmd = c.Add(nullptr, "policy", "the whole-task policy at risk r",
              [p](Context& ctx) { return Policy(ctx, *p); });
  AddTaskFlags(cmd, &p->task);
  AddRisk(cmd, &p->risk)->required();
  cmd->add_option("--deadline", p->deadline, "seconds; adds P(on time)")->check(a3p::Positive());

  auto rc = std::make_shared<CurveArgs>();
  cmd = c.Add(nullptr, "risk-curve", "policies and figures over a grid of r",
              [rc](Context& ctx) { return Curve(ctx, *rc); });
  AddTaskFlags(cmd, &rc->task);
  cmd->add_option("--steps", rc->steps, "grid points")
      ->check(CLI::Range(2, 1001))
      ->capture_default_str();
  cmd->add_option("--deadline", rc->deadline, "seconds; adds P(on time) at each point")
      ->check(a3p::Positive());
}

}  // namespace a3p::tools
