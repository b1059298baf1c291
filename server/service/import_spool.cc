#include "server/service/import_spool.h"

#include <stdlib.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/bytes.h"

namespace a3p::server {
namespace {

constexpr std::size_t kChunk = 1 << 20;  // bytes written or read at a time

void PutOptional(core::ByteWriter& w, const std::optional<std::string>& s) {
  w.Int(s ? 1 : 0);
  if (s) w.String(*s);
}

bool GetOptional(core::ByteReader& r, std::optional<std::string>* s) {
  std::int64_t has = 0;
  if (!r.Int(&has)) return false;
  if (has == 0) {
    s->reset();
    return true;
  }
  s->emplace();
  return r.String(&**s);
}

void Encode(const ImportRow& row, std::string* out) {
  core::ByteWriter w(out);
  w.String(row.robot);
  w.String(row.task);
  w.String(row.step.state);
  PutOptional(w, row.step.approach);
  w.Double(row.step.duration);
  PutOptional(w, row.step.report_id);
  PutOptional(w, row.step.episode);
  PutOptional(w, row.step.next_state);
  PutOptional(w, row.step.at);
  w.Int(row.step.end ? 1 : 0);
}

bool Decode(std::string_view in, ImportRow* row) {
  core::ByteReader r(in);
  std::int64_t end = 0;
  const bool ok = r.String(&row->robot) && r.String(&row->task) && r.String(&row->step.state) &&
                  GetOptional(r, &row->step.approach) && r.Double(&row->step.duration) &&
                  GetOptional(r, &row->step.report_id) && GetOptional(r, &row->step.episode) &&
                  GetOptional(r, &row->step.next_state) && GetOptional(r, &row->step.at) &&
                  r.Int(&end) && r.done();
  row->step.end = end != 0;
  return ok;
}

Status IoError(const char* what) {
  return UnavailableError(std::string("import staging file: ") + what + ": " +
                          std::strerror(errno));
}

}  // namespace

ImportSpool::~ImportSpool() {
  if (file_ != nullptr) std::fclose(file_);
}

Status ImportSpool::Open() {
  const char* dir = std::getenv("TMPDIR");
  std::string path =
      std::string(dir != nullptr && *dir != '\0' ? dir : "/tmp") + "/a3p-import-XXXXXX";
  const int fd = ::mkstemp(path.data());
  if (fd < 0) return IoError(("cannot create in " + path.substr(0, path.rfind('/'))).c_str());
  ::unlink(path.c_str());  // gone when closed, whatever happens to the daemon
  file_ = ::fdopen(fd, "w+b");
  if (file_ == nullptr) {
    ::close(fd);
    return IoError("cannot open");
  }
  return OkStatus();
}

Status ImportSpool::Append(const ImportRow& row) {
  // A record is its length (as ByteWriter::String writes one), then the row: encoded in place,
  // its length filled in after.
  const std::size_t at = buffer_.size();
  buffer_.append(8, '\0');
  Encode(row, &buffer_);
  std::string length;
  core::ByteWriter(&length).Int(static_cast<std::int64_t>(buffer_.size() - at - 8));
  buffer_.replace(at, 8, length);
  ++rows_;
  return buffer_.size() >= kChunk ? Flush() : OkStatus();
}

Status ImportSpool::Flush() {
  if (buffer_.empty()) return OkStatus();
  if (file_ == nullptr) RETURN_IF_ERROR(Open());
  if (std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size())
    return IoError("cannot write (is the disk full?)");
  buffer_.clear();
  return OkStatus();
}

Status ImportSpool::Rewind() {
  read_at_ = 0;
  eof_ = file_ == nullptr;  // small imports never leave the buffer
  if (file_ == nullptr) return OkStatus();
  RETURN_IF_ERROR(Flush());
  if (std::fflush(file_) != 0 || std::fseek(file_, 0, SEEK_SET) != 0)
    return IoError("cannot rewind");
  return OkStatus();
}

StatusOr<bool> ImportSpool::Next(ImportRow* row) {
  for (;;) {
    core::ByteReader r(std::string_view(buffer_).substr(read_at_));
    std::string_view rec;
    const std::size_t before = r.remaining();
    if (r.View(&rec)) {
      read_at_ += before - r.remaining();
      if (!Decode(rec, row)) return DataLossError("import staging file: a record is corrupt");
      return true;
    }
    if (eof_) {
      if (read_at_ != buffer_.size()) return DataLossError("import staging file: truncated");
      return false;
    }
    buffer_.erase(0, read_at_);
    read_at_ = 0;
    const std::size_t had = buffer_.size();
    buffer_.resize(had + kChunk);
    const std::size_t got = std::fread(buffer_.data() + had, 1, kChunk, file_);
    buffer_.resize(had + got);
    if (got < kChunk) {
      if (std::ferror(file_)) return IoError("cannot read");
      eof_ = true;
    }
  }
}

}  // namespace a3p::server
