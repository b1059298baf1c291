#include "clients/tools/import_source.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

namespace a3p::tools {
namespace {

struct Stream {
  std::FILE* f = nullptr;
  bool owned = false;
  std::string head;  // read ahead to find the format; sent first
  std::size_t head_at = 0;
  ~Stream() {
    if (owned && f != nullptr) std::fclose(f);
  }
  std::size_t Read(char* buf, std::size_t n) {
    if (head_at < head.size()) {
      const std::size_t k = std::min(n, head.size() - head_at);
      std::memcpy(buf, head.data() + head_at, k);
      head_at += k;
      return k;
    }
    return std::fread(buf, 1, n, f);
  }
};

bool EndsWith(const std::string& s, const char* tail) {
  const std::size_t n = std::strlen(tail);
  return s.size() >= n && s.compare(s.size() - n, n, tail) == 0;
}

}  // namespace

StatusOr<ImportInput> OpenImport(const std::string& path, const std::string& format) {
  auto s = std::make_shared<Stream>();
  std::optional<std::uint64_t> size;
  if (path == "-") {
    s->f = stdin;
  } else {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
      if (errno == ENOENT) return NotFoundError("no such file");
      if (errno == EACCES) return PermissionDeniedError("permission denied");
      return InvalidArgumentError(std::strerror(errno));
    }
    if (S_ISDIR(st.st_mode)) return InvalidArgumentError("is a directory");
    s->f = std::fopen(path.c_str(), "rb");
    if (s->f == nullptr) {
      return errno == EACCES ? PermissionDeniedError("permission denied")
                             : InvalidArgumentError(std::strerror(errno));
    }
    s->owned = true;
    if (S_ISREG(st.st_mode)) size = static_cast<std::uint64_t>(st.st_size);
  }

  std::string kind = format;
  if (kind == "auto") {
    if (EndsWith(path, ".csv")) {
      kind = "csv";
    } else if (EndsWith(path, ".ndjson") || EndsWith(path, ".jsonl") || EndsWith(path, ".json")) {
      kind = "ndjson";
    } else {
      // Stdin, or a name that does not say: look at the first bytes.
      s->head.resize(4096);
      s->head.resize(std::fread(s->head.data(), 1, s->head.size(), s->f));
      if (std::ferror(s->f)) return InvalidArgumentError(std::strerror(errno));
      std::size_t i = s->head.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
      while (i < s->head.size() && std::isspace(static_cast<unsigned char>(s->head[i]))) ++i;
      kind = i < s->head.size() && s->head[i] == '{' ? "ndjson" : "csv";
    }
  }
  if (kind != "csv" && kind != "ndjson") {
    return InvalidArgumentError("unknown format '" + kind + "' (csv, ndjson or auto)");
  }
  ImportInput in;
  in.content_type = kind == "csv" ? "text/csv" : "application/x-ndjson";
  in.body.read = [s](char* buf, std::size_t n) { return s->Read(buf, n); };
  in.body.size = size;
  return in;
}

}  // namespace a3p::tools
