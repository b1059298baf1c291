// Feeds simulated corridor episodes to a daemon over HTTP, as a robot would: one batch of
// outcomes per request, each with its next state and a report id.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "clients/sim/sampler.h"
#include "tests/daemon.h"

namespace a3p::testing {

// Episodes with approaches drawn uniformly (so every mode is sampled quickly), `per_request`
// outcomes per POST. Returns the number of outcomes sent.
inline int FeedUniformEpisodes(Api& api, const std::string& robot, const std::string& task,
                               int episodes, std::uint64_t seed, int per_request = 600) {
  const sim::Domain d = *sim::LoadDomain(sim::BundledDomainPath("corridor"));
  sim::Sampler sampler(d, seed);
  nlohmann::json batch = nlohmann::json::array();
  int sent = 0;
  auto flush = [&] {
    if (batch.empty()) return;
    const Response r = api.Post("/v1/robots/" + robot + "/tasks/" + task + "/outcomes",
                                nlohmann::json{{"outcomes", batch}}.dump());
    EXPECT_EQ(r.status, 200) << r.body;
    batch = nlohmann::json::array();
  };
  for (int e = 0; e < episodes; ++e) {
    const auto steps = sampler.Episode([&](int s) {
      const auto n = d.states[static_cast<std::size_t>(s)].approaches.size();
      return static_cast<int>(sampler.rng().Next() % n);
    });
    for (const sim::SimStep& st : steps) {
      const auto& spec = d.states[static_cast<std::size_t>(st.state)];
      nlohmann::json o = {
          {"state", spec.name},
          {"approach", spec.approaches[static_cast<std::size_t>(st.approach)].name},
          {"duration", st.draw.duration},
          {"report_id", task + "-" + std::to_string(seed) + "-" + std::to_string(sent)}};
      if (st.draw.next >= 0) {
        o["next_state"] = d.states[static_cast<std::size_t>(st.draw.next)].name;
      } else {
        o["end"] = true;
      }
      batch.push_back(std::move(o));
      ++sent;
    }
    if (static_cast<int>(batch.size()) >= per_request) flush();
  }
  flush();
  return sent;
}

}  // namespace a3p::testing
