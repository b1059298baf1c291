// The command-line conventions every a3p program shares, on CLI11: `--help` prints the usage
// with each option's default, per subcommand (exit 0); `--version` prints the program and its
// version (exit 0); `--flag=value` and `--flag value` both work; a usage error — an unknown
// command, a stray argument, a missing or bad value — prints the reason (exit 2).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "a3p/version.h"

namespace a3p {

inline constexpr int kUsageExit = 2;

// A flag's value that must be a number > 0, refused with the value as given (CLI11's
// PositiveNumber says "not in range 2.2250738585072014e-308 to 1.79...e+308" instead).
inline CLI::Validator Positive() {
  return CLI::Validator(
      [](std::string& v) -> std::string {
        char* end = nullptr;
        const double d = std::strtod(v.c_str(), &end);
        if (end == v.c_str() || *end != '\0' || !(d > 0.0) || d > 1.7e308) {
          return "must be a number > 0 (found '" + v + "')";
        }
        return "";
      },
      "> 0", "POSITIVE");
}

inline void ParseOrExit(CLI::App& app, int argc, char** argv) {
  app.set_version_flag("--version", app.get_name() + " " + kVersion);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    std::exit(app.exit(e));
  } catch (const CLI::CallForAllHelp& e) {
    std::exit(app.exit(e));
  } catch (const CLI::CallForVersion& e) {
    std::exit(app.exit(e));
  } catch (const CLI::ParseError& e) {
    // CLI11 reads an unknown command as "a subcommand is required": say what was typed.
    CLI::App* at = &app;  // the innermost command given (`a3p token frob`: token)
    while (!at->get_subcommands().empty()) at = at->get_subcommands().front();
    const std::vector<std::string> rest = app.remaining();
    if (!at->get_subcommands({}).empty() && !rest.empty() && rest.front().rfind("-", 0) != 0) {
      std::string known;
      for (const CLI::App* sub : at->get_subcommands({})) {
        known += (known.empty() ? "" : ", ") + sub->get_name();
      }
      std::fprintf(stderr, "%s: unknown command '%s' (commands: %s; --help explains them)\n",
                   app.get_name().c_str(), rest.front().c_str(), known.c_str());
      std::exit(kUsageExit);
    }
    std::fprintf(stderr, "%s: ", app.get_name().c_str());
    (void)app.exit(e);
    // A value from the environment: say which variable gave it.
    const std::string what = e.what();
    for (const CLI::Option* o : app.get_options()) {
      const std::string& env = o->get_envname();
      const char* value = env.empty() ? nullptr : std::getenv(env.c_str());
      if (value == nullptr || o->get_lnames().empty()) continue;
      if (what.find("--" + o->get_lnames().front()) == std::string::npos) continue;
      std::fprintf(stderr, "%s: --%s came from the environment: %s=%s\n", app.get_name().c_str(),
                   o->get_lnames().front().c_str(), env.c_str(), value);
    }
    std::exit(kUsageExit);
  }
}

}  // namespace a3p
