// ImportReader: replays an import's staging file (server/service/import_spool.h) ahead of the
// session that appends it, on a thread of its own for a large import, so that decoding the rows
// and the work each row needs of nobody else (its episode's verdict, its report key's hash)
// overlap the store's inserts (server/service/import_session.h, Finish).
//
// Thread safety: one thread calls Next and Recycle. The reader's thread uses the spool, `refused`
// and (under the mutex) the recycled chunks; the caller touches neither of the first two until
// the reader is destroyed.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "a3p/status.h"
#include "server/service/import_spool.h"
#include "server/service/types.h"
#include "storage/store.h"

namespace a3p::server {

// A staged row made ready to append: its task still to be found, its time still to be stamped.
struct ReadyRow {
  std::string robot, task;
  storage::LogRow row;   // task_id and received_ms not set; report_key set
  bool refused = false;  // its episode is left out whole
};

class ImportReader {
 public:
  // Reads `spool` (rewound) from its first row; `refused` says whether a row's episode is left
  // out. `threaded`: ahead, on a thread (inline when no thread can be had).
  ImportReader(ImportSpool* spool, std::function<bool(const ImportRow&)> refused, bool threaded);
  ~ImportReader();  // stops the thread, whatever it was doing
  ImportReader(const ImportReader&) = delete;
  ImportReader& operator=(const ImportReader&) = delete;

  // The next rows, in the spool's order; empty at the end. The spool's error (unreadable,
  // corrupt), once it is reached.
  StatusOr<std::vector<ReadyRow>> Next();
  // Gives a chunk Next returned back, done with: the next Read fills it again (on this VM a
  // fresh page costs ~10 µs, and a new chunk per read kept touching fresh ones).
  void Recycle(std::vector<ReadyRow> chunk);

 private:
  static constexpr std::size_t kChunkRows = 512;
  static constexpr std::size_t kChunksAhead = 8;  // bounds the rows held in memory

  // Reads up to kChunkRows rows; empty at the end.
  StatusOr<std::vector<ReadyRow>> Read();
  void Run();

  ImportSpool* const spool_;
  const std::function<bool(const ImportRow&)> refused_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<StatusOr<std::vector<ReadyRow>>> ready_;  // ends with an empty chunk or an error
  std::vector<std::vector<ReadyRow>> spare_;           // recycled chunks, at most kChunksAhead + 2
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace a3p::server
