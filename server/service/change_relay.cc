#include "server/service/change_relay.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <utility>
#include <vector>

namespace a3p::server {
namespace {

// An announcement: "a3p1" and then each field as <length>:<bytes>, so that no name needs
// escaping: the origin node, the kind, robot, task, time, outcomes and entries; a table event's
// kind, state, approach, mean and entries after it.
constexpr std::string_view kVersion = "a3p1";
constexpr std::chrono::milliseconds kPoll{250};  // how soon a stop is seen

void Field(std::string* out, std::string_view v) {
  *out += std::to_string(v.size());
  *out += ':';
  *out += v;
}

struct Reader {
  std::string_view rest;
  bool ok = true;
  std::string_view Next() {
    const std::size_t colon = rest.find(':');
    if (!ok || colon == std::string_view::npos || colon == 0 || colon > 5) return Fail();
    std::size_t n = 0;
    for (char c : rest.substr(0, colon)) {
      if (c < '0' || c > '9') return Fail();
      n = n * 10 + static_cast<std::size_t>(c - '0');
    }
    if (rest.size() - colon - 1 < n) return Fail();
    const std::string_view v = rest.substr(colon + 1, n);
    rest.remove_prefix(colon + 1 + n);
    return v;
  }
  std::int64_t Int() {
    const std::string s(Next());
    char* end = nullptr;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    if (s.empty() || *end != '\0') ok = false;
    return v;
  }
  std::string_view Fail() {
    ok = false;
    return {};
  }
};

}  // namespace

std::string ChangeRelay::Encode(const Change& c, std::string_view node) {
  std::string out(kVersion);
  Field(&out, node);
  Field(&out, std::to_string(static_cast<int>(c.kind)));
  Field(&out, c.robot);
  Field(&out, c.task);
  for (std::int64_t v : {c.at_ms, c.outcomes, c.entries}) Field(&out, std::to_string(v));
  if (c.event) {
    Field(&out, core::EventKindName(c.event->kind));
    Field(&out, c.event->state);
    Field(&out, c.event->approach);
    char mean[32];
    std::snprintf(mean, sizeof mean, "%.17g", c.event->mean);
    Field(&out, mean);
    Field(&out, std::to_string(c.event->entries));
  }
  return out;
}

std::optional<Change> ChangeRelay::Decode(std::string_view payload) {
  if (!payload.starts_with(kVersion)) return std::nullopt;
  Reader r{payload.substr(kVersion.size())};
  Change c;
  c.origin = r.Next();
  const std::int64_t kind = r.Int();
  if (kind < 0 || kind > static_cast<int>(Change::Kind::kHistory)) return std::nullopt;
  c.kind = static_cast<Change::Kind>(kind);
  c.robot = r.Next();
  c.task = r.Next();
  c.at_ms = r.Int();
  c.outcomes = r.Int();
  c.entries = r.Int();
  if (!r.ok) return std::nullopt;
  if (!r.rest.empty()) {
    const std::optional<core::EventKind> ek = core::ParseEventKind(r.Next());
    core::Event e{ek.value_or(core::EventKind::kModeCreated),
                  std::string(r.Next()),
                  std::string(r.Next()),
                  0.0,
                  0,
                  std::nullopt};
    const std::string mean(r.Next());
    char* end = nullptr;
    e.mean = std::strtod(mean.c_str(), &end);
    e.entries = r.Int();
    if (!ek || !r.ok || mean.empty() || *end != '\0' || !r.rest.empty()) return std::nullopt;
    c.event = std::move(e);
  }
  if (c.origin.empty() || c.robot.empty() || c.task.empty()) return std::nullopt;
  return c;
}

ChangeRelay::ChangeRelay(std::unique_ptr<storage::Store> out, std::unique_ptr<storage::Store> in,
                         std::string node, ChangeFeed* feed)
    : out_(std::move(out)),
      in_(std::move(in)),
      node_(std::move(node)),
      feed_(feed),
      tell_([this] { Tell(); }),
      hear_([this] { Hear(); }) {}

ChangeRelay::~ChangeRelay() {
  stop_.store(true);
  tell_.join();
  hear_.join();
}

void ChangeRelay::Tell() {
  std::uint64_t after = feed_->last();
  std::vector<std::string> payloads;
  while (!stop_.load()) {
    const ChangeFeed::Batch b = feed_->Since(after, kPoll);
    payloads.clear();
    for (const Change& c : b.changes) {
      after = c.seq;
      if (c.origin.empty()) payloads.push_back(Encode(c, node_));
    }
    // Not sent when the database is away: the others' streams reload, as after any gap.
    if (!payloads.empty()) (void)out_->Announce(payloads);
  }
}

void ChangeRelay::Hear() {
  bool ok = true;
  while (!stop_.load()) {
    StatusOr<std::vector<std::string>> heard = in_->Announcements(kPoll);
    if (!heard.ok()) {
      if (ok)
        std::fprintf(stderr, "a3pd: hearing other nodes' changes failed (%s); retrying\n",
                     heard.status().ToString().c_str());
      ok = false;
      for (int i = 0; i < 4 && !stop_.load(); ++i) std::this_thread::sleep_for(kPoll);
      continue;
    }
    ok = true;
    for (const std::string& payload : *heard) {
      std::optional<Change> c = Decode(payload);
      if (c && c->origin != node_) feed_->Publish(std::move(*c));
    }
  }
}

}  // namespace a3p::server
