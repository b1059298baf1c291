// ImportChecks: what an imported row must be, given the rows before it, so that the tables learn
// only what the robots did (docs/api.md, "Import"). Each row is checked as the body streams in:
//
//  - an episode's rows are contiguous: a row of an episode that already ended in this import
//    (another episode's row, or an `end`, came between) is refused, naming the line it ended at
//    (sort the log by episode, keeping the order inside each);
//  - `seq`, when given, increases within an episode (a shuffled log is refused, not learned);
//  - a CSV row with an empty approach is a plain state, unless its state is a learning one (one
//    with approaches in the task's definition, table, or earlier rows of this import): then the
//    empty approach is a missing value, refused;
//  - an episode with a refused row is refused whole (`EpisodeRefused`): without that row its
//    steps would be joined around the gap into transitions no robot made. A row the parser could
//    not read counts for the episode around it (the good rows just before and after it).
//
// And it names rows without a report id: a key from the import's source, the row's content and
// how many identical rows came before it in this import, so a re-import of the same log (or the
// same log with some lines fixed or removed) counts every row once. Without a source no key is
// made: such rows count again at every import.
//
// Thread safety: one thread uses it (the import's).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <unordered_map>
#include <utility>

#include "server/service/id_set.h"
#include "server/service/ledger.h"
#include "server/service/types.h"

namespace a3p::server {

class ImportChecks {
 public:
  struct Refusal {
    std::string field;  // the row's field it is about ("" for the row as a whole)
    std::string reason;
  };

  // `source`: what the rows' keys are made from (empty: no keys).
  ImportChecks(Ledger* ledger, std::string source) : ledger_(ledger), source_(std::move(source)) {}

  // Checks `row` (its report id may be set); nullopt when it may be staged.
  std::optional<Refusal> Check(ImportRow& row);
  // A row the parser refused but whose robot, task and episode it read: its episode is refused,
  // and the row still counts where it stands for the episodes around it.
  void Rejected(const ImportRow& row);
  // A line the parser could not read at all came after the rows checked so far.
  void Unreadable();
  // Whether the rows of (robot, task, episode) are all left out.
  bool EpisodeRefused(const ImportRow& row) const;
  std::int64_t episodes_refused() const { return static_cast<std::int64_t>(refused_.size()); }
  std::int64_t keyed_rows() const { return keyed_; }

 private:
  using Key = std::pair<std::string, std::string>;  // robot, task
  struct TaskTrack {
    std::optional<std::string> episode;  // of the last row (absent: not in an episode)
    std::int64_t episode_line = 0;       // its first line
    std::optional<std::int64_t> seq;     // the last row's seq in that episode
    bool open = false;                   // the last row left its episode open
    std::int64_t last_line = 0;          // of the last row
    // The episodes that ended in this import (by the hash of their id), and the line each ended
    // at.
    std::unordered_map<std::uint64_t, std::int64_t> ended_at;
    std::set<std::string> learning;  // states with approaches
    bool learning_loaded = false;
  };
  TaskTrack& Track(const ImportRow& row);
  void Refuse(const ImportRow& row);
  std::optional<Refusal> Structure(TaskTrack& t, const ImportRow& row);
  void NameRow(ImportRow& row);

  Ledger* ledger_;
  std::string source_;
  std::map<Key, TaskTrack> tracks_;
  std::set<std::tuple<std::string, std::string, std::string>> refused_;  // robot, task, episode
  // The episode the last row left open.
  std::optional<std::tuple<std::string, std::string, std::string>> last_episode_;
  // The contents of the rows keyed in this import, and how often each came past the first time.
  IdSet contents_;
  std::unordered_map<std::uint64_t, std::uint32_t> repeats_;
  std::int64_t keyed_ = 0;
};

}  // namespace a3p::server
