#include "server/service/import_checks.h"

#include <cstdio>

namespace a3p::server {
namespace {

// FNV-1a, 64 bits, over the parts of a row's content, each followed by a separator no id holds.
class Fnv {
 public:
  Fnv& Add(std::string_view s) {
    for (unsigned char c : s) h_ = (h_ ^ c) * 0x100000001b3ULL;
    h_ = (h_ ^ 0x1f) * 0x100000001b3ULL;
    return *this;
  }
  Fnv& Opt(const std::optional<std::string>& s) { return Add(s ? std::string_view(*s) : "\x1e"); }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 0xcbf29ce484222325ULL;
};

// A 64-bit mix (the splitmix64 finaliser): two keys from one content differ in every bit.
std::uint64_t Mix(std::uint64_t x) {
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

std::uint64_t EpisodeHash(const std::string& episode) { return Fnv().Add(episode).value(); }

}  // namespace

ImportChecks::TaskTrack& ImportChecks::Track(const ImportRow& row) {
  TaskTrack& t = tracks_[{row.robot, row.task}];
  if (!t.learning_loaded) {
    t.learning_loaded = true;
    if (std::shared_ptr<TaskState> live = ledger_->Find(row.robot, row.task)) {
      std::lock_guard<std::mutex> l(live->mu);
      for (const auto& [state, pairs] : live->table->states()) {
        if (!pairs.empty()) t.learning.insert(state);
      }
      if (live->definition) {
        for (const StateDefinition& sd : live->definition->states) {
          if (!sd.approaches.empty()) t.learning.insert(sd.state);
        }
      }
    }
  }
  return t;
}

void ImportChecks::Refuse(const ImportRow& row) {
  if (row.step.episode) refused_.insert({row.robot, row.task, *row.step.episode});
}

bool ImportChecks::EpisodeRefused(const ImportRow& row) const {
  return row.step.episode && refused_.contains({row.robot, row.task, *row.step.episode});
}

void ImportChecks::Rejected(const ImportRow& row) {
  TaskTrack& t = Track(row);
  (void)Structure(t, row);
  Refuse(row);
  last_episode_.reset();
}

void ImportChecks::Unreadable() {
  // The episode of the row before it may have gone on in that line: it is refused (its last
  // readable step would be learned as its end, or joined to its next one).
  if (last_episode_) refused_.insert(*last_episode_);
}

std::optional<ImportChecks::Refusal> ImportChecks::Structure(TaskTrack& t, const ImportRow& row) {
  const StepIn& s = row.step;
  std::optional<Refusal> refusal;
  const bool continues = s.episode && t.open && t.episode == s.episode;
  if (!continues && t.open && t.episode) {  // the open episode ends before this row
    t.ended_at[EpisodeHash(*t.episode)] = t.last_line;
    t.open = false;
  }
  if (s.episode && !continues) {
    if (const auto it = t.ended_at.find(EpisodeHash(*s.episode)); it != t.ended_at.end()) {
      refusal = Refusal{"episode",
                        "episode " + *s.episode + " ended at line " + std::to_string(it->second) +
                            " (another episode's row, or its end, came between): the rows of an "
                            "episode must be contiguous; sort the log by episode, keeping the "
                            "order inside each"};
    }
    t.episode = s.episode;
    t.episode_line = row.line;
    t.seq.reset();
  }
  if (!s.episode) t.episode.reset();
  if (!refusal && s.episode && s.seq) {
    if (t.seq && *s.seq <= *t.seq) {
      refusal = Refusal{"seq", std::to_string(*s.seq) + " is not after " + std::to_string(*t.seq) +
                                   " (line " + std::to_string(t.last_line) + ") in episode " +
                                   *s.episode + ": the steps of an episode come in seq order"};
    }
    t.seq = s.seq;
  }
  if (!refusal && row.blank_approach && t.learning.contains(s.state)) {
    refusal = Refusal{"approach", "is empty, but " + s.state +
                                      " is a learning state (its other rows, or the task, name "
                                      "approaches): a missing value, not a plain state"};
  }
  t.open = s.episode.has_value() && !s.end;
  if (s.episode && s.end) t.ended_at[EpisodeHash(*s.episode)] = row.line;
  t.last_line = row.line;
  return refusal;
}

std::optional<ImportChecks::Refusal> ImportChecks::Check(ImportRow& row) {
  TaskTrack& t = Track(row);
  std::optional<std::tuple<std::string, std::string, std::string>> episode;
  if (row.step.episode) episode.emplace(row.robot, row.task, *row.step.episode);
  last_episode_ = row.step.end ? std::nullopt : episode;
  if (std::optional<Refusal> r = Structure(t, row)) {
    Refuse(row);
    return r;
  }
  if (row.step.approach) t.learning.insert(row.step.state);
  NameRow(row);
  return std::nullopt;
}

void ImportChecks::NameRow(ImportRow& row) {
  if (row.step.report_id || source_.empty()) return;
  const StepIn& s = row.step;
  char duration[32];
  std::snprintf(duration, sizeof duration, "%.17g", s.duration);
  const std::uint64_t content =
      Fnv()
          .Add(source_)
          .Add(row.robot)
          .Add(row.task)
          .Add(s.state)
          .Opt(s.approach)
          .Add(duration)
          .Opt(s.episode)
          .Opt(s.next_state)
          .Add(s.end ? "end" : "")
          .Opt(s.at)
          .Opt(s.seq ? std::optional<std::string>(std::to_string(*s.seq)) : std::nullopt)
          .value();
  // The k-th row of this content in the import (k from 0): identical rows stay apart, and a
  // line removed or fixed elsewhere changes no other row's key.
  std::uint32_t k = 0;
  if (contents_.Insert({{content, 0}, 0, 0}) != IdSet::Found::kNo) k = ++repeats_[content];
  char id[24];
  std::snprintf(id, sizeof id, "row:%016llx",
                static_cast<unsigned long long>(Mix(content + 0x9e3779b97f4a7c15ULL * (k + 1ULL))));
  row.step.report_id = id;
  ++keyed_;
}

}  // namespace a3p::server
