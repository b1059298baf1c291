// AnswerCache: answers of the pure queries (table, decision without exploration, policy, risk
// curve, history), keyed by the request and valid while the task's version is unchanged: robots
// ask the same question many times between two updates of a table. Bounded: full, it starts over.
//
// Thread safety: safe for concurrent use.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

namespace a3p::server {

class AnswerCache {
 public:
  static constexpr std::size_t kMaxEntries = 4096;

  // The key of a request: its path and its (sorted) query parameters.
  static std::string Key(std::string_view path,
                         const std::multimap<std::string, std::string>& query);
  std::optional<std::string> Get(const std::string& key, std::uint64_t version) const;
  void Put(const std::string& key, std::uint64_t version, std::string body);

 private:
  struct Entry {
    std::uint64_t version = 0;
    std::string body;
  };
  mutable std::mutex mu_;
  std::unordered_map<std::string, Entry> entries_;
};

}  // namespace a3p::server
