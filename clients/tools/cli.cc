// a3p: the command-line client of a3pd, for people and scripts (docs/contract.md §7).
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "a3p/client.h"
#include "clients/tools/print_table.h"

namespace {

using namespace a3p;

constexpr const char* kUsage = R"(usage: a3p [--server URL] [--json] COMMAND [options]

commands:
  import FILE [--mode strict|skip]     stream a .csv or .ndjson file of logged durations
  table --robot R --task T             the learned A3P table
  decision --robot R --task T --state S --risk r [--deadline D]
  policy --robot R --task T --risk r [--deadline D]
  risk-curve --robot R --task T [--steps N]

options:
  --server URL   the daemon (default $A3P_SERVER, else http://127.0.0.1:7433)
  --json         print the daemon's JSON answer as it is
exit codes: 0 done; 2 usage; 3 daemon unreachable; 4 request refused (4xx); 5 daemon error
)";

[[noreturn]] void Usage(const std::string& why) {
  std::fprintf(stderr, "a3p: %s\n%s", why.c_str(), kUsage);
  std::exit(2);
}

int Fail(const Status& s) {
  std::fprintf(stderr, "a3p: %s\n", s.ToString().c_str());
  switch (s.code()) {
    case StatusCode::kUnavailable:
      return 3;
    case StatusCode::kInvalidArgument:
    case StatusCode::kNotFound:
    case StatusCode::kFailedPrecondition:
    case StatusCode::kResourceExhausted:
    case StatusCode::kAlreadyExists:
    case StatusCode::kOutOfRange:
      return 4;
    default:
      return 5;
  }
}

double Number(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0') Usage(flag + " needs a number");
  return x;
}

void PrintFigures(const client::Figures& f) {
  std::printf("expected %.2f s, VaR %.2f s, CVaR %.2f s, outlier probability %.4f", f.expected_time,
              f.var, f.cvar, f.outlier_probability);
  if (f.deadline_probability) std::printf(", P(on time) %.4f", *f.deadline_probability);
  std::printf("\n");
}

std::string PolicyText(const std::map<std::string, std::string>& p) {
  std::string s;
  for (const auto& [state, approach] : p) s += (s.empty() ? "" : ", ") + state + ": " + approach;
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  std::string server =
      std::getenv("A3P_SERVER") != nullptr ? std::getenv("A3P_SERVER") : "http://127.0.0.1:7433";
  bool as_json = false;
  std::vector<std::string> positional;
  std::map<std::string, std::string> opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (a == "--json") {
      as_json = true;
    } else if (a.rfind("--", 0) == 0) {
      if (i + 1 >= argc) Usage(a + " needs a value");
      (a == "--server" ? server : opt[a]) = argv[++i];
    } else {
      positional.push_back(a);
    }
  }
  if (positional.empty()) Usage("no command");
  const std::string cmd = positional[0];
  client::ClientOptions options;
  options.server = server;
  client::Client c(options);
  auto need = [&](const char* flag) {
    const auto it = opt.find(flag);
    if (it == opt.end()) Usage(cmd + " needs " + flag);
    return it->second;
  };
  const std::vector<std::string> known_flags = {"--robot",    "--task",  "--state", "--risk",
                                                "--deadline", "--steps", "--mode"};
  for (const auto& [k, v] : opt) {
    bool ok = false;
    for (const auto& n : known_flags) ok |= k == n;
    if (!ok) Usage("unknown option " + k);
  }

  if (cmd == "import") {
    if (positional.size() != 2) Usage("import needs one FILE");
    const std::string& file = positional[1];
    const bool ndjson = file.size() > 7 && (file.ends_with(".ndjson") || file.ends_with(".jsonl"));
    const std::string mode = opt.contains("--mode") ? opt["--mode"] : "strict";
    const bool tty = isatty(STDERR_FILENO) != 0;
    auto progress = [tty](std::uint64_t sent, std::uint64_t total) {
      if (!tty || total == 0) return;
      const int width = 40;
      const int filled = static_cast<int>(width * sent / total);
      std::fprintf(stderr, "\r  [%s%s] %3d%%  %.1f/%.1f MB",
                   std::string(static_cast<std::size_t>(filled), '#').c_str(),
                   std::string(static_cast<std::size_t>(width - filled), ' ').c_str(),
                   static_cast<int>(100 * sent / total), static_cast<double>(sent) / 1e6,
                   static_cast<double>(total) / 1e6);
    };
    StatusOr<client::ImportAnswer> r =
        c.Import(file, ndjson ? "application/x-ndjson" : "text/csv", mode, progress);
    if (tty) std::fputc('\n', stderr);
    if (!r.ok()) return Fail(r.status());
    if (as_json) {
      std::printf("%s\n", r->json.c_str());
      return 0;
    }
    std::printf("%lld rows read, %lld accepted, %lld duplicates, %lld rejected\n",
                static_cast<long long>(r->rows), static_cast<long long>(r->accepted),
                static_cast<long long>(r->duplicates), static_cast<long long>(r->rejected_count));
    for (const auto& x : r->rejected) {
      std::printf("  line %lld%s%s: %s\n", static_cast<long long>(x.line),
                  x.field.empty() ? "" : " ", x.field.c_str(), x.reason.c_str());
    }
    return 0;
  }

  const std::string robot = need("--robot"), task = need("--task");
  if (cmd == "table") {
    StatusOr<client::TableView> t = c.Table(robot, task);
    if (!t.ok()) return Fail(t.status());
    if (as_json) return std::printf("%s\n", t->json.c_str()) < 0 ? 5 : 0;
    std::printf("%s/%s (%s): %lld outcomes, %lld entries\n", robot.c_str(), task.c_str(),
                t->profile.c_str(), static_cast<long long>(t->outcomes),
                static_cast<long long>(t->entries));
    tools::PrintTable(*t);
    return 0;
  }
  if (cmd == "decision") {
    const std::string state = need("--state");
    const double risk = Number("--risk", need("--risk"));
    std::optional<double> deadline;
    if (opt.contains("--deadline")) deadline = Number("--deadline", opt["--deadline"]);
    StatusOr<client::Decision> d = c.Decide(robot, task, state, risk, deadline);
    if (!d.ok()) return Fail(d.status());
    if (as_json) return std::printf("%s\n", d->json.c_str()) < 0 ? 5 : 0;
    std::printf("in %s at r = %g: %s\n  ", state.c_str(), risk, d->approach.c_str());
    PrintFigures(d->figures);
    for (const auto& [a, f] : d->alternatives) {
      std::printf("  %-10s ", a.c_str());
      PrintFigures(f);
    }
    return 0;
  }
  if (cmd == "policy") {
    const double risk = Number("--risk", need("--risk"));
    std::optional<double> deadline;
    if (opt.contains("--deadline")) deadline = Number("--deadline", opt["--deadline"]);
    StatusOr<client::PolicyAnswer> p = c.Policy(robot, task, risk, deadline);
    if (!p.ok()) return Fail(p.status());
    if (as_json) return std::printf("%s\n", p->json.c_str()) < 0 ? 5 : 0;
    std::printf("policy at r = %g from %s (%s): %s\n  ", risk, p->start.c_str(), p->method.c_str(),
                PolicyText(p->policy).c_str());
    PrintFigures(p->figures);
    return 0;
  }
  if (cmd == "risk-curve") {
    const int steps =
        opt.contains("--steps") ? static_cast<int>(Number("--steps", opt["--steps"])) : 21;
    StatusOr<client::RiskCurveAnswer> rc = c.RiskCurve(robot, task, steps);
    if (!rc.ok()) return Fail(rc.status());
    if (as_json) return std::printf("%s\n", rc->json.c_str()) < 0 ? 5 : 0;
    std::printf("  %6s %10s %10s %8s  policy\n", "risk", "expected", "CVaR", "P(out)");
    for (const auto& pt : rc->points) {
      std::printf("  %6.3f %10.2f %10.2f %8.4f  %s\n", pt.risk, pt.figures.expected_time,
                  pt.figures.cvar, pt.figures.outlier_probability, PolicyText(pt.policy).c_str());
    }
    for (const auto& sw : rc->switch_points) {
      std::printf("switch at r = %.3f: {%s} -> {%s}\n", sw.risk, PolicyText(sw.from).c_str(),
                  PolicyText(sw.to).c_str());
    }
    return 0;
  }
  Usage("unknown command " + cmd);
}
