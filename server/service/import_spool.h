// ImportSpool: the staging area of one import. Validated rows are appended to an unlinked
// temporary file (in $TMPDIR, else /tmp) while the body streams in, so an import holds no lock and
// little memory however slowly its client sends; Finish (server/service/import_session.h) reads
// them back under the store lock. Records are length-prefixed byte strings (core/bytes.h).
//
// Thread safety: one thread uses a spool.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include "a3p/status.h"
#include "server/service/types.h"

namespace a3p::server {

class ImportSpool {
 public:
  ImportSpool() = default;
  ~ImportSpool();
  ImportSpool(const ImportSpool&) = delete;
  ImportSpool& operator=(const ImportSpool&) = delete;

  Status Append(const ImportRow& row);
  // Ends writing and starts reading from the first row.
  Status Rewind();
  // The next row; false at the end. REQUIRES: Rewind() was called.
  StatusOr<bool> Next(ImportRow* row);
  std::int64_t rows() const { return rows_; }

 private:
  Status Open();
  Status Flush();

  std::FILE* file_ = nullptr;
  std::string buffer_;  // records not yet written, or read and not yet decoded
  std::size_t read_at_ = 0;
  bool eof_ = false;
  std::int64_t rows_ = 0;
};

}  // namespace a3p::server
