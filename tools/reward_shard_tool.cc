// reward_shard: which shard serves which model (or client id), as clients route it.
#include "core/base/check.h"
#include "protocol/shards.h"
#include "tools/cli/args.h"
#include "tools/client_commands.h"

namespace evb::tools {

namespace {
constexpr const char* kUsage =
    "usage: reward_shard --shards URL1,URL2,... [--shard-by model|client] --keys NAME1,NAME2,...\n"
    "prints one line per key: the key, its shard index and the shard's URL, as reward_client --shards\n"
    "routes it (FNV-1a 64 of the key modulo the shard count; the same on every host). Use it to place\n"
    "models on servers (--shard-by model) or to see which server a client id uses (--shard-by client).\n";
}  // namespace

int RunRewardShard(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  return RunTool("reward_shard", kUsage, argc, argv, out, err, [&](Args& args) {
    const protocol::ShardMap map =
        protocol::ShardMap::Parse(args.TakeRequired("shards", "the servers' URLs, comma-separated"),
                                  args.TakeString("shard-by", "model"));
    const std::string keys = args.TakeRequired("keys", "model names (or client ids), comma-separated");
    args.RejectRest("reward_shard");
    size_t at = 0;
    for (;;) {
      const size_t comma = keys.find(',', at);
      const std::string key = keys.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
      EVB_THROW_UNLESS(!key.empty(), "an empty key in --keys");
      const size_t k = map.ShardOf(key);
      out << key << " " << k << " " << map.urls()[k] << "\n";
      if (comma == std::string::npos) break;
      at = comma + 1;
    }
    return 0;
  });
}

}  // namespace evb::tools
