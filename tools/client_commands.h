#pragma once

#include <ostream>

namespace evb::tools {

/// The tools that talk to a running reward_server, callable in-process. Each returns the exit
/// code: 0 success, 2 bad input or options (or input the server refused), 3 no server reached
/// in time, 1 internal error.
int RunRewardClient(int argc, const char* const* argv, std::ostream& out, std::ostream& err);
int RunRewardStatus(int argc, const char* const* argv, std::ostream& out, std::ostream& err);
int RunRewardLoad(int argc, const char* const* argv, std::ostream& out, std::ostream& err);
/// Which shard serves which model or client id (exit 0, 2 bad options).
int RunRewardShard(int argc, const char* const* argv, std::ostream& out, std::ostream& err);
/// The fault-injecting relay between clients and a server (exit 0 when stopped, 2 bad options).
int RunFaultRelay(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace evb::tools
