// The paper's experiment written out (the measurements: clients/sim/report.h): Table II beside
// the paper's on stdout, DIR/results.json, the figures' data and images
// (clients/sim/report_figures.h).
#pragma once

#include <string>
#include <vector>

#include "clients/sim/domain.h"
#include "clients/sim/report.h"

namespace a3p::sim {

// Prints Table II and the policies, writes DIR/results.json, the figures' data and (when gnuplot
// is installed) DIR/fig5_entries.png and DIR/fig6_policies_<profile>.png. `how` says how the run
// was made ("in-process", "over HTTP"). Returns false when DIR cannot be written.
bool WriteReport(const std::string& dir, const Domain& d,
                 const std::vector<ProfileReport>& profiles, double seconds,
                 const std::string& how);

}  // namespace a3p::sim
