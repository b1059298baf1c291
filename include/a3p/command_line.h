// The command-line conventions every a3p program shares, on CLI11: `--help` prints the usage
// with each option's default (exit 0); a usage error prints the reason (exit 2).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdlib>

namespace a3p {

inline constexpr int kUsageExit = 2;

inline void ParseOrExit(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    std::exit(app.exit(e));
  } catch (const CLI::ParseError& e) {
    (void)app.exit(e);
    std::exit(kUsageExit);
  }
}

}  // namespace a3p
