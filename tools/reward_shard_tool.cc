// reward_shard: which shard serves which model (or client id), as clients route it.
#include <string>
#include <vector>

#include "core/base/check.h"
#include "protocol/shards.h"
#include "tools/cli/flags.h"
#include "tools/client_commands.h"

namespace evb::tools {

namespace {
constexpr const char* kAbout =
    "reward_shard: prints one line per key: the key, its shard index and the shard's URL, as reward_client --shards\n"
    "routes it (jump consistent hashing of the key's FNV-1a 64 hash; the same on every host). Use it to place\n"
    "models on servers (--shard-by model) or to see which server a client id uses (--shard-by client).\n"
    "--from-shards OLD: instead, the keys that move going from the layout OLD to --shards, one line each\n"
    "(key, old index, new index, new URL), then how many of the keys move.";
}  // namespace

int RunRewardShard(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "reward_shard");
  std::string shards, shard_by = "model", keys;
  app.add_option("--shards", shards, "the servers, comma-separated, each REQUEST_URL or REQUEST_URL|REPLY_URL")
      ->required();
  app.add_option("--shard-by", shard_by, "model or client")->capture_default_str();
  app.add_option("--keys", keys, "model names (or client ids), comma-separated")->required();
  std::string from_shards;
  app.add_option("--from-shards", from_shards, "an earlier layout's URLs: print the keys that move from it");
  return cli::RunTool(app, argc, argv, out, err, [&] {
    const protocol::ShardMap map = protocol::ShardMap::Parse(shards, shard_by);
    std::vector<std::string> list;
    size_t at = 0;
    for (;;) {
      const size_t comma = keys.find(',', at);
      list.push_back(keys.substr(at, comma == std::string::npos ? std::string::npos : comma - at));
      EVB_THROW_UNLESS(!list.back().empty(), "an empty key in --keys");
      if (comma == std::string::npos) break;
      at = comma + 1;
    }
    if (!from_shards.empty()) {
      const protocol::ShardMap old = protocol::ShardMap::Parse(from_shards, shard_by);
      const auto moves = protocol::MovesBetween(old, map, list);
      for (const auto& m : moves) out << m.key << " " << m.from << " " << m.to << " " << map.urls()[m.to] << "\n";
      out << moves.size() << " of " << list.size() << " keys move (" << old.size() << " -> " << map.size()
          << " shards)\n";
      return 0;
    }
    for (const auto& key : list) {
      const size_t k = map.ShardOf(key);
      out << key << " " << k << " " << map.urls()[k] << "\n";
    }
    return 0;
  });
}

}  // namespace evb::tools
