// The learned table as people read it, shared by the CLI and the simulator.
#pragma once

#include <cstdio>

#include "a3p/client.h"

namespace a3p::tools {

inline void PrintTable(const client::TableView& t) {
  std::printf("  %-16s %-10s %8s %9s  modes: mean +- sd (probability)\n", "state", "approach", "n",
              "Q (s)");
  for (const auto& s : t.states) {
    for (const auto& p : s.approaches) {
      std::printf("  %-16s %-10s %8lld %9.2f ", s.state.c_str(), p.approach.c_str(),
                  static_cast<long long>(p.n), p.q);
      for (const auto& m : p.modes) {
        std::printf(" %.2f+-%.2f (%.3f%s%s)", m.mean, m.sd, m.probability,
                    m.outlier ? ", outlier" : "", m.tentative ? ", tentative" : "");
      }
      std::printf("\n");
    }
  }
}

}  // namespace a3p::tools
