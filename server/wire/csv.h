// CSV rows of POST /v1/import (RFC 4180 fields: quotes, doubled quotes; one record per line).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/service/types.h"

namespace a3p::server {

// The columns of an import file: robot,task,state,approach,duration first, then any of
// episode, seq, report_id, at, in any order.
class CsvLayout {
 public:
  // Parses the header line; the reason when it is not a valid header.
  static std::optional<std::string> Parse(std::string_view header, CsvLayout* out);
  // Parses one data line into a row; on failure names the column and the reason.
  bool Row(std::string_view line, ImportRow* out, std::string* field, std::string* reason) const;

 private:
  enum Column { kEpisode, kSeq, kReportId, kAt };
  std::vector<Column> extra_;
};

// Splits one line into fields; false on an unterminated quote.
bool SplitCsv(std::string_view line, std::vector<std::string>* fields);

}  // namespace a3p::server
