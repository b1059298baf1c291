#include "server/service/change_relay.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <utility>
#include <vector>

#include "server/service/validate.h"

namespace a3p::server {
namespace {

// An announcement: "a3p2" and then each field as <length>:<bytes>, so that no name needs
// escaping: the origin node, its run and the announcement's number; for a change, its kind,
// robot, task, time, outcomes and entries, and a table event's kind, state, approach, mean and
// entries after them.
constexpr std::string_view kVersion = "a3p2";
constexpr std::chrono::seconds kBeat{1};         // how soon a hearer finds a lost announcement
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
  std::int64_t Int() {  // decimal digits, a minus sign at most, and no more than 18 of them
    const std::string_view s = Next();
    const std::string_view digits = s.starts_with('-') ? s.substr(1) : s;
    if (digits.empty() || digits.size() > 18 ||
        digits.find_first_not_of("0123456789") != std::string_view::npos) {
      ok = false;
      return 0;
    }
    return std::strtoll(std::string(s).c_str(), nullptr, 10);
  }
  std::string_view Fail() {
    ok = false;
    return {};
  }
};

}  // namespace

std::string ChangeRelay::Encode(const Announcement& a) {
  std::string out(kVersion);
  Field(&out, a.origin);
  Field(&out, a.run);
  Field(&out, std::to_string(a.number));
  if (!a.change) return out;
  const Change& c = *a.change;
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

std::optional<ChangeRelay::Announcement> ChangeRelay::Decode(std::string_view payload) {
  if (!payload.starts_with(kVersion)) return std::nullopt;
  Reader r{payload.substr(kVersion.size())};
  Announcement a;
  a.origin = r.Next();
  a.run = r.Next();
  const std::int64_t number = r.Int();
  if (!r.ok || !ValidId(a.origin) || !ValidId(a.run) || number < 1) return std::nullopt;
  a.number = static_cast<std::uint64_t>(number);
  if (r.rest.empty()) return a;  // a beat
  Change c;
  c.origin = a.origin;
  const std::int64_t kind = r.Int();
  if (kind < 0 || kind > static_cast<int>(Change::Kind::kGap)) return std::nullopt;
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
  const bool gap = c.kind == Change::Kind::kGap;
  if (gap ? !c.robot.empty() || !c.task.empty() || c.event
          : !ValidId(c.robot) || !ValidId(c.task)) {
    return std::nullopt;
  }
  a.change = std::move(c);
  return a;
}

ChangeRelay::ChangeRelay(std::unique_ptr<storage::Store> out, std::unique_ptr<storage::Store> in,
                         std::string node, ChangeFeed* feed)
    : out_(std::move(out)), in_(std::move(in)), node_(std::move(node)), feed_(feed) {
  // Listening before the node serves: a change another node makes once this one answers is
  // heard. (Failed, the thread listens when the database is back.)
  if (StatusOr<std::vector<std::string>> first = in_->Announcements(std::chrono::milliseconds(0));
      first.ok()) {
    Publish(*first);
  }
  tell_ = std::thread([this] { Tell(); });
  hear_ = std::thread([this] { Hear(); });
}

void ChangeRelay::Publish(const std::vector<std::string>& heard) {
  for (const std::string& payload : heard) {
    std::optional<Announcement> a = Decode(payload);
    if (!a || a->origin == node_) continue;
    // The next of its run, or the first of a new run (the node restarted); a node first heard
    // now missed nothing this one could have heard.
    auto [it, first] = heard_.try_emplace(a->origin, a->run, a->number);
    auto& [run, last] = it->second;
    if (!first && a->number != (run == a->run ? last + 1 : 1)) Gap();
    run = a->run;
    last = a->number;
    if (a->change) feed_->Publish(std::move(*a->change));
  }
}

void ChangeRelay::Gap() {
  Change gap;
  gap.kind = Change::Kind::kGap;
  gap.origin = node_;
  feed_->Publish(std::move(gap));
}

ChangeRelay::~ChangeRelay() {
  stop_.store(true);
  tell_.join();
  hear_.join();
}

void ChangeRelay::Tell() {
  std::uint64_t after = feed_->last();
  // This run's name: a hearer tells a restart (numbers from 1 again) from a loss.
  const std::string run =
      "r" + std::to_string(std::random_device{}()) + "." +
      std::to_string(std::chrono::system_clock::now().time_since_epoch().count() % 1000000007);
  Announcement a{node_, run, 0, std::nullopt};
  std::vector<std::string> payloads;
  auto last_told = std::chrono::steady_clock::now();
  while (!stop_.load()) {
    const ChangeFeed::Batch b = feed_->Since(after, kPoll);
    payloads.clear();
    if (b.lost) {  // the feed dropped changes before this thread read them
      Change gap;
      gap.kind = Change::Kind::kGap;
      a.change = std::move(gap);
      a.number++;
      payloads.push_back(Encode(a));
    }
    for (const Change& c : b.changes) {
      after = c.seq;
      if (!c.origin.empty()) continue;  // heard from another node: told by that node
      a.change = c;
      a.number++;
      payloads.push_back(Encode(a));
    }
    const auto now = std::chrono::steady_clock::now();
    if (payloads.empty() && now - last_told < kBeat) continue;
    if (payloads.empty()) {  // a beat: the number so far, so that a lost one is found
      a.change.reset();
      a.number++;
      payloads.push_back(Encode(a));
    }
    // Not told (the database away): the hearers find the numbers missing.
    (void)out_->Announce(payloads);
    last_told = now;
  }
}

void ChangeRelay::Hear() {
  bool ok = true;
  while (!stop_.load()) {
    StatusOr<std::vector<std::string>> heard = in_->Announcements(kPoll);
    if (!heard.ok()) {
      if (ok) {
        std::fprintf(stderr, "a3pd: hearing other nodes' changes failed (%s); retrying\n",
                     heard.status().ToString().c_str());
      }
      ok = false;
      for (int i = 0; i < 4 && !stop_.load(); ++i) std::this_thread::sleep_for(kPoll);
      continue;
    }
    if (!ok) {  // heard again: what was told meanwhile is lost, and the numbers start over
      Gap();
      heard_.clear();
    }
    ok = true;
    Publish(*heard);
  }
}

}  // namespace a3p::server
