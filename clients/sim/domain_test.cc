#include "clients/sim/domain.h"

#include <gtest/gtest.h>

namespace a3p::sim {
namespace {

TEST(DomainTest, BundledCorridorHasSeventeenTrueEntries) {
  const StatusOr<Domain> d = LoadDomain(BundledDomainPath("corridor"));
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_EQ(d->TrueEntries(), 17);
  EXPECT_EQ(d->states[static_cast<std::size_t>(d->start)].name, "START");
  const int nav = d->Index("NAV_PACKED");
  ASSERT_GE(nav, 0);
  EXPECT_EQ(d->states[static_cast<std::size_t>(nav)].approaches.size(), 3u);
}

TEST(DomainTest, EveryBundledDomainParses) {
  for (const char* name :
       {"corridor", "close_modes", "wide_mode", "far_outlier", "short_durations"}) {
    const StatusOr<Domain> d = LoadDomain(BundledDomainPath(name));
    EXPECT_TRUE(d.ok()) << name << ": " << d.status().ToString();
  }
}

TEST(DomainTest, ErrorsNameTheFieldByJsonPointer) {
  struct Case {
    const char* json;
    const char* pointer;
  };
  const Case cases[] = {
      {"{", ""},
      {R"({"name": "x", "start": "A", "states": []})", "/states"},
      {R"({"name": "x", "start": "A", "states": [{"state": "bad id!", "approaches": []}]})",
       "/states/0/state"},
      {R"({"name": "x", "start": "A", "states": [{"state": "A", "approaches": [{"approach": "a",
          "modes": [{"probability": 0.5, "mean": 1, "sd": 1}]}]}]})",
       "/states/0/approaches/0/modes"},
      {R"({"name": "x", "start": "A", "states": [{"state": "A", "approaches": [{"approach": "a",
          "modes": [{"probability": 1, "mean": -1, "sd": 1}]}]}]})",
       "/states/0/approaches/0/modes/0/mean"},
      {R"({"name": "x", "start": "A", "states": [{"state": "A", "approaches": [{"approach": "a",
          "modes": [{"probability": 1, "mean": 1, "sd": 1}], "next": {"B": 1}}]}]})",
       "/states/0/approaches/0/next/B"},
      {R"({"name": "x", "start": "Z", "states": [{"state": "A", "duration": {"mean": 1, "sd": 1}}]})",
       "/start"},
  };
  for (const Case& c : cases) {
    const StatusOr<Domain> d = ParseDomain(c.json);
    ASSERT_FALSE(d.ok()) << c.json;
    EXPECT_EQ(d.status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(d.status().message().rfind(std::string(c.pointer) + ":", 0), 0u)
        << d.status().message();
  }
}

}  // namespace
}  // namespace a3p::sim
