// The learner is general, not tuned to the corridor: the bundled domains of other shapes, learned
// through the same experiment loop (behaviour policy, exploration), must be recovered exactly.
#include <gtest/gtest.h>

#include <cmath>

#include "bench/experiment.h"

namespace a3p {
namespace {

void ExpectRecoversExactly(const char* name, std::int64_t episodes) {
  const sim::Domain d = *sim::LoadDomain(sim::BundledDomainPath(name));
  std::vector<sim::PairError> learned, oracle;
  const int seeds = 5;
  for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
    bench::ExperimentOptions o;
    o.seed = seed;
    o.episodes = episodes;
    const auto r = bench::RunExperiment(d, o);
    EXPECT_EQ(r.entries_final, d.TrueEntries()) << name << " seed " << seed;
    ASSERT_TRUE(r.episodes_to_converge.has_value()) << name << " seed " << seed;
    if (learned.empty()) {
      learned = r.learned;
      oracle = r.oracle;
      continue;
    }
    for (std::size_t i = 0; i < learned.size(); ++i) {
      learned[i].mse_prob += r.learned[i].mse_prob;
      learned[i].mse_mean += r.learned[i].mse_mean;
      oracle[i].mse_prob += r.oracle[i].mse_prob;
      oracle[i].mse_mean += r.oracle[i].mse_mean;
    }
  }
  // Averaged over the seeds, within 1.5x of the oracle; the floor (a 0.1 % error of probability,
  // 3 % of the narrowest sd for means) keeps rows where both are all but zero from comparing noise.
  for (std::size_t i = 0; i < learned.size(); ++i) {
    const auto& spec = d.states[static_cast<std::size_t>(d.Index(learned[i].state))];
    double sd_min = INFINITY;
    for (const auto& a : spec.approaches) {
      if (a.name != learned[i].approach) continue;
      for (const auto& m : a.modes) sd_min = std::min(sd_min, m.sd);
    }
    EXPECT_LE(learned[i].mse_prob / seeds, 1.5 * oracle[i].mse_prob / seeds + 1e-6)
        << name << " " << learned[i].state << "/" << learned[i].approach;
    EXPECT_LE(learned[i].mse_mean / seeds,
              1.5 * oracle[i].mse_mean / seeds + 1e-3 * sd_min * sd_min)
        << name << " " << learned[i].state << "/" << learned[i].approach;
  }
}

TEST(DomainsTest, CloseButSeparateModesAreRecovered) {
  ExpectRecoversExactly("close_modes", 50000);
}
TEST(DomainsTest, WideModeStaysOneMode) { ExpectRecoversExactly("wide_mode", 50000); }
TEST(DomainsTest, OnePercentFarOutlierIsRecovered) { ExpectRecoversExactly("far_outlier", 100000); }
TEST(DomainsTest, VeryShortDurationsAreRecovered) {
  ExpectRecoversExactly("short_durations", 50000);
}

}  // namespace
}  // namespace a3p
