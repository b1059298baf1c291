#include "clients/sim/report_figures.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace a3p::sim {
namespace {

// The figures are drawn in any folder: gnuplot is not run through a shell, and its script names
// the data files relative to the folder, so a quote or a space in the path breaks nothing.
TEST(ReportFiguresTest, FiguresAreDrawnInAFolderWhoseNameHasQuotesAndSpaces) {
  if (!OnPath("gnuplot")) GTEST_SKIP() << "gnuplot is not installed (scripts/setup.sh adds it)";
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("a3p 'figures' \"x\" $(id) " + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "fig5_entries.dat") << "# e robust_mean robust_min robust_max\n"
                                             "10 3 2 4\n100 8 7 9\n1000 17 17 17\n";
  std::ofstream(dir / "fig6_robust.dat") << "0 1 1\n100 0.5 0.1\n200 0.001 0.000001\n";
  EXPECT_TRUE(PlotFigures(dir.string(), 17, 1, {"robust"}, {"robust"}));
  EXPECT_GT(std::filesystem::file_size(dir / "fig5_entries.png"), 1000u);
  EXPECT_GT(std::filesystem::file_size(dir / "fig6_policies_robust.png"), 1000u);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace a3p::sim
