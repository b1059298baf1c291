#include "server/service/import_reader.h"

#include <exception>
#include <system_error>
#include <utility>

#include "server/service/task_state.h"

namespace a3p::server {

ImportReader::ImportReader(ImportSpool* spool, std::function<bool(const ImportRow&)> refused,
                           bool threaded)
    : spool_(spool), refused_(std::move(refused)) {
  if (!threaded) return;
  try {
    thread_ = std::thread([this] { Run(); });
  } catch (const std::system_error&) {
    // No thread to be had (a process limit): Next reads inline.
  }
}

ImportReader::~ImportReader() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

StatusOr<std::vector<ReadyRow>> ImportReader::Read() {
  std::vector<ReadyRow> out;
  {
    std::lock_guard<std::mutex> l(mu_);
    if (!spare_.empty()) {
      out = std::move(spare_.back());
      spare_.pop_back();
    }
  }
  out.reserve(kChunkRows);
  ImportRow in;
  while (out.size() < kChunkRows) {
    ASSIGN_OR_RETURN(const bool more, spool_->Next(&in));
    if (!more) break;
    ReadyRow& r = out.emplace_back();
    r.refused = refused_(in);
    r.robot = std::move(in.robot);
    r.task = std::move(in.task);
    if (!r.refused) r.row = ToLogRow(std::move(in.step), 0, 0);
  }
  return out;
}

void ImportReader::Run() {
  for (;;) {
    StatusOr<std::vector<ReadyRow>> chunk = InternalError("reading an import's staged rows");
    try {
      chunk = Read();
    } catch (const std::exception& e) {  // no memory for a chunk: the import fails, said
      chunk = InternalError(std::string("reading an import's staged rows: ") + e.what());
    }
    const bool last = !chunk.ok() || chunk->empty();
    std::unique_lock<std::mutex> l(mu_);
    // (A deque's push_back can throw only for want of memory, as the chunk itself: then the
    // process is out of memory, whatever this thread does.)
    cv_.wait(l, [&] { return stop_ || ready_.size() < kChunksAhead; });
    if (stop_) return;
    ready_.push_back(std::move(chunk));
    l.unlock();
    cv_.notify_all();
    if (last) return;
  }
}

void ImportReader::Recycle(std::vector<ReadyRow> chunk) {
  chunk.clear();
  std::lock_guard<std::mutex> l(mu_);
  if (spare_.size() < kChunksAhead + 2) spare_.push_back(std::move(chunk));
}

StatusOr<std::vector<ReadyRow>> ImportReader::Next() {
  if (!thread_.joinable()) return Read();
  std::unique_lock<std::mutex> l(mu_);
  cv_.wait(l, [&] { return !ready_.empty(); });
  StatusOr<std::vector<ReadyRow>> chunk = std::move(ready_.front());
  // The end (an empty chunk or an error) stays, so that every later call answers it again.
  const bool last = !chunk.ok() || chunk->empty();
  if (last) {
    ready_.front() = chunk;
  } else {
    ready_.pop_front();
  }
  l.unlock();
  cv_.notify_all();
  return chunk;
}

}  // namespace a3p::server
