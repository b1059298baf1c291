#include "bench/fidelity_plot.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "core/policy.h"

namespace a3p::bench {

PlotPanel PanelOf(const Shape& shape, const core::Table& learned) {
  PlotPanel p;
  p.title = shape.name;
  const core::TaskModel model = core::ModelFromTable(learned).value();
  for (int i = 0; i <= 24; ++i) {
    const double r = std::pow(10.0, -2.0 + 2.0 * i / 24.0);
    p.risks.push_back(r);
    p.truth.push_back(shape.truth.cvar(r));
    p.answered.push_back(core::BestPolicy(model, model.start, r).figures.cvar);
  }
  return p;
}

bool WritePlot(const std::vector<PlotPanel>& panels, const std::string& path) {
  const int cols = 4, w = 240, h = 170, pad = 36;
  const int rows = static_cast<int>((panels.size() + cols - 1) / cols);
  std::ofstream f(path);
  f << "<svg xmlns='http://www.w3.org/2000/svg' width='" << cols * w << "' height='"
    << rows * h + 30 << "' font-family='sans-serif' font-size='10'>\n"
    << "<rect width='100%' height='100%' fill='white'/>\n"
    << "<text x='8' y='16' font-size='12'>CVaR_r against r (log axis, 0.01 to 1), N = 2000: "
       "truth (grey, thick) and a3p's answer (blue)</text>\n";
  for (std::size_t i = 0; i < panels.size(); ++i) {
    const PlotPanel& p = panels[i];
    const int x0 = static_cast<int>(i % cols) * w + pad;
    const int y0 = static_cast<int>(i / cols) * h + 30 + 14;
    const int pw = w - pad - 10, ph = h - 44;
    double lo = 1e300, hi = -1e300;
    for (const auto* v : {&p.truth, &p.answered}) {
      for (double y : *v) {
        lo = std::min(lo, y);
        hi = std::max(hi, y);
      }
    }
    if (!(hi > lo)) hi = lo + 1;
    auto X = [&](double r) { return x0 + pw * (std::log10(r) + 2.0) / 2.0; };
    auto Y = [&](double y) { return y0 + ph - ph * (y - lo) / (hi - lo); };
    f << "<text x='" << x0 << "' y='" << y0 - 3 << "'>" << p.title << "</text>\n"
      << "<rect x='" << x0 << "' y='" << y0 << "' width='" << pw << "' height='" << ph
      << "' fill='none' stroke='#ccc'/>\n"
      << "<text x='" << x0 - 3 << "' y='" << y0 + 8 << "' text-anchor='end'>"
      << static_cast<int>(std::round(hi)) << "</text>\n"
      << "<text x='" << x0 - 3 << "' y='" << y0 + ph << "' text-anchor='end'>"
      << static_cast<int>(std::round(lo)) << "</text>\n"
      << "<text x='" << x0 << "' y='" << y0 + ph + 11 << "'>0.01</text><text x='" << x0 + pw
      << "' y='" << y0 + ph + 11 << "' text-anchor='end'>1</text>\n";
    const std::pair<const std::vector<double>*, const char*> lines[] = {
        {&p.truth, "stroke='#999' stroke-width='4'"},
        {&p.answered, "stroke='#1f5fbf' stroke-width='1.5'"}};
    for (const auto& [v, style] : lines) {
      f << "<polyline fill='none' " << style << " points='";
      for (std::size_t k = 0; k < p.risks.size(); ++k) {
        f << X(p.risks[k]) << "," << Y((*v)[k]) << " ";
      }
      f << "'/>\n";
    }
  }
  f << "</svg>\n";
  return static_cast<bool>(f);
}

}  // namespace a3p::bench
