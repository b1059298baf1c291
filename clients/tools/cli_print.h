// How the a3p CLI prints figures, policies and numbers for people (the commands' text output).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace a3p::tools {

// "expected 12.00 s, VaR ..., CVaR ..., outlier probability ..." (and P(on time)), one line.
void PrintFigures(const nlohmann::json& figures);
// "STATE: approach, ..." of a {state: approach} object.
std::string PolicyText(const nlohmann::json& policy);
// A number as a query value: every digit a double holds.
std::string Num(double v);

}  // namespace a3p::tools
