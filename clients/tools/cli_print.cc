#include "clients/tools/cli_print.h"

#include <cstdio>
#include <sstream>
#include <string>

namespace a3p::tools {

namespace {

// " (95 %: lo-hi)" from the answer's intervals, or nothing where there is none.
std::string IntervalText(const nlohmann::json& f, const char* name) {
  const auto iv = f.find("intervals");
  if (iv == f.end() || !iv->contains(name) || !(*iv)[name].is_array()) return "";
  char buf[64];
  std::snprintf(buf, sizeof buf, " (95 %%: %.2f-%.2f)", (*iv)[name][0].get<double>(),
                (*iv)[name][1].get<double>());
  return buf;
}

}  // namespace

void PrintFigures(const nlohmann::json& f) {
  std::printf("expected %.2f s%s, VaR %.2f s, CVaR %.2f s%s, outlier probability %.4f",
              f.value("expected_time", 0.0), IntervalText(f, "expected_time").c_str(),
              f.value("var", 0.0), f.value("cvar", 0.0), IntervalText(f, "cvar").c_str(),
              f.value("outlier_probability", 0.0));
  if (f.contains("deadline_probability")) {
    std::printf(", P(on time) %.4f", f["deadline_probability"].get<double>());
  }
  if (f.contains("intervals") && f["intervals"].contains("unknown")) {
    std::printf(" [no interval: %s]", f["intervals"]["unknown"].get<std::string>().c_str());
  }
  if (f.value("extrapolated", false)) {
    if (f.contains("largest_observed")) {
      std::printf(" [extrapolated: the model's tail beyond the longest seen, %.2f s]",
                  f["largest_observed"].get<double>());
    } else {
      std::printf(" [extrapolated: the model's tail beyond what was seen]");
    }
  }
  std::printf("\n");
}

std::string PolicyText(const nlohmann::json& p) {
  std::string s;
  for (const auto& [state, approach] : p.items()) {
    s += (s.empty() ? "" : ", ") + state + ": " + approach.get<std::string>();
  }
  return s;
}

std::string Num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

}  // namespace a3p::tools
