#include "clients/sim/report_figures.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace a3p::sim {
namespace {

// Runs `program` with `args` in `dir` and waits; its exit code (-1 when it could not run).
int RunIn(const std::string& dir, const std::string& program, const std::string& arg) {
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    if (::chdir(dir.c_str()) != 0) std::_Exit(126);
    ::execlp(program.c_str(), program.c_str(), arg.c_str(), static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

bool OnPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::istringstream folders(path != nullptr ? path : "");
  for (std::string folder; std::getline(folders, folder, ':');) {
    // Appended piece by piece: gcc 12 warns falsely (-Wrestrict) on a + "/" + b here.
    std::string file = folder.empty() ? std::string(".") : folder;
    file += '/';
    file += program;
    if (::access(file.c_str(), X_OK) == 0) return true;
  }
  return false;
}

bool PlotFigures(const std::string& dir, int true_entries, std::size_t seeds,
                 const std::vector<std::string>& curves, const std::vector<std::string>& fig6) {
  if (!OnPath("gnuplot")) {
    std::fprintf(stderr, "gnuplot not found: figure data written, no images\n");
    return false;
  }
  std::ofstream g(dir + "/figures.gp");
  g << "set terminal pngcairo size 900,560 font 'sans,11'\n"
       "set output 'fig5_entries.png'\n"
       "set title 'Fig. 5: table entries against episodes (mean, min-max over "
    << seeds
    << " seeds)'\nset xlabel 'episodes'\nset ylabel 'entries'\nset logscale x\nset key top left\n"
       "set grid\nset yrange [0:*]\n";
  g << "plot " << true_entries << " title 'true entries' lw 2 dt 2 lc 'black'";
  int col = 2;
  for (const std::string& name : curves) {
    const char* colour = name == "paper" ? "#d95f02" : "#1b6ac9";
    g << ", 'fig5_entries.dat' using 1:" << col + 1 << ":" << col + 2
      << " with filledcurves fs transparent solid 0.25 lc '" << colour << "' title '" << name
      << " min-max', '' using 1:" << col << " with lines lw 2 lc '" << colour << "' title '" << name
      << " mean'";
    col += 3;
  }
  g << "\nunset logscale x\nset logscale y\nset format y '10^{%T}'\nset yrange [1e-6:1.5]\n"
       "set key top right\n";
  for (const std::string& name : fig6) {
    g << "set output 'fig6_policies_" << name << ".png'\nset title 'Fig. 6 (" << name
      << "): P(total time > t), Q-learning policy vs A3P risk-averse (r = 0)'\n"
         "set xlabel 't (s)'\nset ylabel 'fraction of episodes longer than t'\n"
         "plot 'fig6_"
      << name
      << ".dat' using 1:2 with lines lw 2 title 'Q-learning (risk-neutral)', '' using 1:3 with "
         "lines lw 2 title 'A3P r = 0 (risk-averse)'\n";
  }
  g.close();
  if (RunIn(dir, "gnuplot", "figures.gp") != 0) {
    std::fprintf(stderr, "gnuplot failed; the figures' data are in %s\n", dir.c_str());
    return false;
  }
  return true;
}

}  // namespace a3p::sim
