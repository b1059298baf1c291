// The figure of bench/fidelity: per shape, the true CVaR curve against the answered one (N = 2000,
// seed 1), r from 0.01 to 1 on a log axis; an SVG of small multiples, no dependencies.
#pragma once

#include <string>
#include <vector>

#include "bench/shapes.h"
#include "core/table.h"

namespace a3p::bench {

struct PlotPanel {
  std::string title;
  std::vector<double> risks, truth, answered;
};

PlotPanel PanelOf(const Shape& shape, const core::Table& learned);
// Returns false when the file could not be written.
bool WritePlot(const std::vector<PlotPanel>& panels, const std::string& path);

}  // namespace a3p::bench
