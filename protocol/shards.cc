#include "protocol/shards.h"

#include <set>

#include "core/base/check.h"

namespace evb::protocol {

uint64_t StableHash(const std::string& key) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : key) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

size_t JumpBucket(uint64_t key, size_t buckets) {
  EVB_DEMAND(buckets >= 1);
  // the bucket a key is in changes only when a new bucket j is drawn for it; the draws come from a
  // 64-bit linear congruential sequence seeded by the key, and the jumps between draws are sized
  // so that each new bucket takes its fair share from all the old ones
  int64_t bucket = -1, next = 0;
  while (next < static_cast<int64_t>(buckets)) {
    bucket = next;
    key = key * 2862933555777941757ULL + 1;
    next = static_cast<int64_t>(static_cast<double>(bucket + 1) *
                                (static_cast<double>(1LL << 31) / static_cast<double>((key >> 33) + 1)));
  }
  return static_cast<size_t>(bucket);
}

std::vector<ShardMove> MovesBetween(const ShardMap& from, const ShardMap& to, const std::vector<std::string>& keys) {
  std::vector<ShardMove> moves;
  for (const auto& key : keys) {
    const size_t a = from.ShardOf(key), b = to.ShardOf(key);
    if (a != b) moves.push_back({key, a, b});
  }
  return moves;
}

ShardMap::ShardMap(std::vector<std::string> urls, ShardBy by, std::vector<std::string> reply_urls)
    : urls_(std::move(urls)), by_(by), reply_urls_(std::move(reply_urls)) {
  EVB_THROW_UNLESS(!urls_.empty(), "a shard map needs at least one server URL");
  if (reply_urls_.empty()) reply_urls_.assign(urls_.size(), "");
  EVB_THROW_UNLESS(reply_urls_.size() == urls_.size(),
                   "a shard map has " << urls_.size() << " request URLs but " << reply_urls_.size() << " reply URLs");
  std::set<std::string> seen;
  for (const auto& u : urls_) {
    EVB_THROW_UNLESS(!u.empty(), "an empty shard URL");
    EVB_THROW_UNLESS(seen.insert(u).second, "the shard URL " << u << " is given twice");
  }
  // two shards answering on one reply URL would mix their status messages
  std::set<std::string> replies;
  for (const auto& u : reply_urls_)
    EVB_THROW_UNLESS(u.empty() || replies.insert(u).second, "the shard reply URL " << u << " is given twice");
}

namespace {
std::vector<std::string> Split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  size_t at = 0;
  for (;;) {
    const size_t next = text.find(separator, at);
    parts.push_back(text.substr(at, next == std::string::npos ? std::string::npos : next - at));
    if (next == std::string::npos) break;
    at = next + 1;
  }
  return parts;
}
}  // namespace

ShardMap ShardMap::Parse(const std::string& shards, const std::string& by) {
  EVB_THROW_UNLESS(by == "model" || by == "client", "--shard-by must be model or client, got '" << by << "'");
  std::vector<std::string> urls, reply_urls;
  for (const std::string& shard : Split(shards, ',')) {
    const std::vector<std::string> parts = Split(shard, '|');
    EVB_THROW_UNLESS(parts.size() <= 2, "the shard '" << shard << "' has more than one '|' (REQUEST_URL|REPLY_URL)");
    EVB_THROW_UNLESS(parts.size() == 1 || !parts[1].empty(),
                     "the shard '" << shard << "' has an empty reply URL after '|' (leave out the '|' for the "
                                   << "request URL's port + 1)");
    urls.push_back(parts[0]);
    reply_urls.push_back(parts.size() == 2 ? parts[1] : "");
  }
  return ShardMap(std::move(urls), by == "model" ? ShardBy::kModel : ShardBy::kClient, std::move(reply_urls));
}

size_t ShardMap::ShardOf(const std::string& key) const {
  return JumpBucket(StableHash(key), urls_.size());
}

}  // namespace evb::protocol
