#include "server/http/answer_cache.h"

namespace a3p::server {

std::string AnswerCache::Key(std::string_view path,
                             const std::multimap<std::string, std::string>& query) {
  std::string key(path);
  for (const auto& [k, v] : query) key += "\n" + k + "=" + v;
  return key;
}

std::optional<std::string> AnswerCache::Get(const std::string& key, std::uint64_t version) const {
  std::lock_guard<std::mutex> l(mu_);
  const auto it = entries_.find(key);
  if (it == entries_.end() || it->second.version != version) return std::nullopt;
  return it->second.body;
}

void AnswerCache::Put(const std::string& key, std::uint64_t version, std::string body) {
  std::lock_guard<std::mutex> l(mu_);
  if (entries_.size() >= kMaxEntries) entries_.clear();
  entries_[key] = {version, std::move(body)};
}

}  // namespace a3p::server
