// CSV rows of POST /v1/import (RFC 4180 fields: quotes, doubled quotes; one record per line).
//
// The header names the columns, in any order, case and surrounding blanks aside:
//   needed    robot, task, state, approach, duration
//   optional  episode, seq, report_id, at, next_state, end
// Other names loggers use are read as these (kAliases in csv.cc, listed in docs/api.md), and a
// mapping given with the import (?columns=robot=robot_id,duration=secs) names the header's own
// columns. Columns that are none of these are ignored, and named in the answer; a header that
// lacks a needed column, or names one twice, is refused with what it has.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/service/types.h"

namespace a3p::server {

class CsvLayout {
 public:
  // field -> the header's name for it (from ?columns=).
  using Mapping = std::map<std::string, std::string>;
  // Parses a mapping "field=column,field=column"; the reason when it is not one (an unknown
  // field, a field mapped twice, an empty name).
  static std::optional<std::string> ParseMapping(std::string_view text, Mapping* out);

  // Parses the header line; the reason when it is not a valid header, quoting what it found.
  static std::optional<std::string> Parse(std::string_view header, const Mapping& mapping,
                                          CsvLayout* out);
  // Parses one data line into a row; on failure names the column and the reason, and says in
  // `identified` whether the row's robot, task and episode were read all the same (then `out`
  // has them: the import refuses that episode).
  bool Row(std::string_view line, ImportRow* out, std::string* field, std::string* reason,
           bool* identified) const;
  // The header's columns that are none of the fields, as named there.
  const std::vector<std::string>& ignored() const { return ignored_; }

 private:
  enum Field {
    kRobot,
    kTask,
    kState,
    kApproach,
    kDuration,
    kEpisode,
    kSeq,
    kReportId,
    kAt,
    kNextState,
    kEnd,
    kFields,
    kIgnored = kFields,
  };
  std::vector<Field> columns_;  // per column of the header
  std::vector<std::string> ignored_;
};

// Splits one line into fields; false on an unterminated quote.
bool SplitCsv(std::string_view line, std::vector<std::string>* fields);

}  // namespace a3p::server
