#include "clients/tools/cli_print.h"

#include <cstdio>
#include <sstream>

namespace a3p::tools {

void PrintFigures(const nlohmann::json& f) {
  std::printf("expected %.2f s, VaR %.2f s, CVaR %.2f s, outlier probability %.4f",
              f.value("expected_time", 0.0), f.value("var", 0.0), f.value("cvar", 0.0),
              f.value("outlier_probability", 0.0));
  if (f.contains("deadline_probability")) {
    std::printf(", P(on time) %.4f", f["deadline_probability"].get<double>());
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
