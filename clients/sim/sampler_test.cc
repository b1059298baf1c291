#include "clients/sim/sampler.h"

#include <gtest/gtest.h>

#include <cmath>

namespace a3p::sim {
namespace {

const Domain& Corridor() {
  static const Domain d = *LoadDomain(BundledDomainPath("corridor"));
  return d;
}

TEST(SamplerTest, SameSeedGivesSameEpisodes) {
  Sampler a(Corridor(), 9), b(Corridor(), 9);
  for (int i = 0; i < 100; ++i) {
    const auto ea = a.Episode([](int) { return 0; });
    const auto eb = b.Episode([](int) { return 0; });
    ASSERT_EQ(ea.size(), eb.size());
    for (std::size_t k = 0; k < ea.size(); ++k) EXPECT_EQ(ea[k].draw.duration, eb[k].draw.duration);
  }
}

TEST(SamplerTest, PinnedFirstDrawsOfTheStream) {
  Rng rng(1);
  EXPECT_EQ(rng.Next(), 0xb3f2af6d0fc710c5ULL);
}

TEST(SamplerTest, ModeFrequenciesAndMomentsMatchTheDomain) {
  // NAV_PACKED/shared: 0.475 N(75,5), 0.025 N(300,5), 0.5 N(150,5). 200,000 draws, fixed seed:
  // each frequency within 5 standard errors, each mode's mean within 5 standard errors.
  Sampler s(Corridor(), 3);
  const int nav = Corridor().Index("NAV_PACKED");
  const int shared = Corridor().ApproachIndex(nav, "shared");
  const int n = 200000;
  std::vector<int> count(3, 0);
  std::vector<double> sum(3, 0.0);
  for (int i = 0; i < n; ++i) {
    const Draw d = s.DrawApproach(nav, shared);
    ++count[static_cast<std::size_t>(d.mode)];
    sum[static_cast<std::size_t>(d.mode)] += d.duration;
    EXPECT_EQ(d.next, Corridor().Index("TASK"));
  }
  const auto& modes = Corridor()
                          .states[static_cast<std::size_t>(nav)]
                          .approaches[static_cast<std::size_t>(shared)]
                          .modes;
  for (std::size_t k = 0; k < 3; ++k) {
    const double p = modes[k].probability;
    EXPECT_NEAR(count[k] / double(n), p, 5 * std::sqrt(p * (1 - p) / n));
    EXPECT_NEAR(sum[k] / count[k], modes[k].mean, 5 * modes[k].sd / std::sqrt(count[k]));
  }
}

}  // namespace
}  // namespace a3p::sim
