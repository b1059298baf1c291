// core_bench: the speed of the core's hot paths (Google Benchmark).
//
//   update    one learning update of a pair that already holds its modes (both profiles; a
//             corridor NAV_PACKED/tele pair with 3 modes, and an 8-mode pair);
//   decision  the decision query in the corridor's START state at r = 0;
//   policy    the whole-policy query of the corridor at r = 0 and r = 1;
//   baseline  Welford's update alone, measured in the same run, so that the update's figure can
//             be read as a ratio to the cheapest possible work per sample.
// Targets: an update <= 2 us median, the corridor policy <= 100 us (small against the HTTP
// round trip that docs/ops.md measures).
#include <benchmark/benchmark.h>

#include "bench/experiment.h"
#include "core/moments.h"

namespace {

using namespace a3p;

const sim::Domain& Corridor() {
  static const sim::Domain d = *sim::LoadDomain(sim::BundledDomainPath("corridor"));
  return d;
}

const core::Table& LearnedCorridor() {
  static const auto r = [] {
    bench::ExperimentOptions o;
    o.episodes = 20000;
    return bench::RunExperiment(Corridor(), o);
  }();
  return *r.table;
}

std::vector<double> Durations(const std::vector<std::pair<double, double>>& modes, int n) {
  sim::Rng rng(7);
  std::vector<double> xs;
  for (int i = 0; i < n; ++i) {
    const auto& [mean, sd] = modes[static_cast<std::size_t>(i) % modes.size()];
    xs.push_back(std::max(1e-3, mean + sd * rng.Normal()));
  }
  return xs;
}

void UpdateBench(benchmark::State& state, core::Profile profile,
                 const std::vector<std::pair<double, double>>& modes) {
  const std::vector<double> warm = Durations(modes, 20000);
  const std::vector<double> xs = Durations(modes, 1 << 16);
  auto learner = core::MakeLearner(profile, {});
  for (double x : warm) learner->Add(x);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(learner->Add(xs[i++ & (xs.size() - 1)]));
  }
}

const std::vector<std::pair<double, double>> kTele{{120, 10}, {240, 10}, {480, 10}};
const std::vector<std::pair<double, double>> kEight{{10, 1},  {30, 1},  {60, 2},  {100, 3},
                                                    {150, 4}, {220, 5}, {300, 6}, {420, 8}};

void BM_UpdateRobust3(benchmark::State& s) { UpdateBench(s, core::Profile::kRobust, kTele); }
void BM_UpdateRobust8(benchmark::State& s) { UpdateBench(s, core::Profile::kRobust, kEight); }
void BM_UpdatePaper3(benchmark::State& s) { UpdateBench(s, core::Profile::kPaper, kTele); }
void BM_UpdatePaper8(benchmark::State& s) { UpdateBench(s, core::Profile::kPaper, kEight); }

void BM_TableApply(benchmark::State& state) {
  core::Table table(core::Profile::kRobust);
  const std::vector<double> xs = Durations(kTele, 1 << 16);
  for (int i = 0; i < 20000; ++i)
    table.Apply({"NAV_PACKED", "tele", xs[static_cast<std::size_t>(i)], "TASK", false});
  std::size_t i = 0;
  for (auto _ : state) {
    table.Apply({"NAV_PACKED", "tele", xs[i++ & (xs.size() - 1)], "TASK", false});
  }
}

void BM_BaselineWelford(benchmark::State& state) {
  const std::vector<double> xs = Durations(kTele, 1 << 16);
  core::Moments m;
  std::size_t i = 0;
  for (auto _ : state) {
    m.Add(xs[i++ & (xs.size() - 1)]);
    benchmark::DoNotOptimize(m);
  }
}

void BM_DecisionStart(benchmark::State& state) {
  const core::TaskModel model = *core::ModelFromTable(LearnedCorridor());
  for (auto _ : state) benchmark::DoNotOptimize(core::Decide(model, model.start, 0.0));
}

void BM_PolicyCorridor(benchmark::State& state) {
  const double r = static_cast<double>(state.range(0)) / 100.0;
  const core::TaskModel model = *core::ModelFromTable(LearnedCorridor());
  for (auto _ : state) benchmark::DoNotOptimize(core::BestPolicy(model, model.start, r));
}

void BM_ModelFromTable(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(core::ModelFromTable(LearnedCorridor()));
}

}  // namespace

BENCHMARK(BM_BaselineWelford);
BENCHMARK(BM_UpdateRobust3);
BENCHMARK(BM_UpdateRobust8);
BENCHMARK(BM_UpdatePaper3);
BENCHMARK(BM_UpdatePaper8);
BENCHMARK(BM_TableApply);
BENCHMARK(BM_ModelFromTable)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DecisionStart)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PolicyCorridor)->Arg(0)->Arg(100)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
