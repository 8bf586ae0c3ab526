// reward_shard: which shard serves which model (or client id), as clients route it.
#include "core/base/check.h"
#include "protocol/shards.h"
#include "tools/cli/flags.h"
#include "tools/client_commands.h"

namespace evb::tools {

namespace {
constexpr const char* kAbout =
    "reward_shard: prints one line per key: the key, its shard index and the shard's URL, as reward_client --shards\n"
    "routes it (FNV-1a 64 of the key modulo the shard count; the same on every host). Use it to place\n"
    "models on servers (--shard-by model) or to see which server a client id uses (--shard-by client).";
}  // namespace

int RunRewardShard(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "reward_shard");
  std::string shards, shard_by = "model", keys;
  app.add_option("--shards", shards, "the servers' URLs, comma-separated")->required();
  app.add_option("--shard-by", shard_by, "model or client")->capture_default_str();
  app.add_option("--keys", keys, "model names (or client ids), comma-separated")->required();
  return cli::RunTool(app, argc, argv, out, err, [&] {
    const protocol::ShardMap map = protocol::ShardMap::Parse(shards, shard_by);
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
