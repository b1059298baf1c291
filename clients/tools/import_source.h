// The body of `a3p import`: a file, or stdin for "-", streamed as it is read, and its format —
// given (--format csv|ndjson), or found: by the file's extension (.csv; .ndjson, .jsonl, .json),
// else by its content (a first character '{', after a byte order mark and blanks, is NDJSON).
#pragma once

#include <string>

#include "a3p/client.h"
#include "a3p/status.h"

namespace a3p::tools {

struct ImportInput {
  client::BodySource body;
  std::string content_type;  // text/csv or application/x-ndjson
};

// NotFound (a missing file), PermissionDenied, InvalidArgument (a directory, an unknown
// format): the CLI tells them as local file errors.
StatusOr<ImportInput> OpenImport(const std::string& path, const std::string& format);

}  // namespace a3p::tools
