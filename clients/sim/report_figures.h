// The reproduction's figures as images: Fig. 5 (table entries against episodes) and Fig. 6 (the
// policies' total-time tails), drawn by gnuplot from the data files clients/sim/report_output.h
// wrote into DIR. gnuplot runs in DIR with a script that names the files by their bare names,
// started without a shell: any folder name works, quotes and spaces included.
#pragma once

#include <string>
#include <vector>

namespace a3p::sim {

// Writes DIR/figures.gp and runs gnuplot on it: DIR/fig5_entries.png from fig5_entries.dat
// (its columns per profile in `curves` order), DIR/fig6_policies_NAME.png from fig6_NAME.dat for
// each name of `fig6`. Says on stderr when gnuplot is not installed or fails; false then.
bool PlotFigures(const std::string& dir, int true_entries, std::size_t seeds,
                 const std::vector<std::string>& curves, const std::vector<std::string>& fig6);

// Whether `program` is an executable file in one of $PATH's folders.
bool OnPath(const std::string& program);

}  // namespace a3p::sim
