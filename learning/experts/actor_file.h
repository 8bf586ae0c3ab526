#pragma once

#include <string>

#include "learning/rl/agent.h"

namespace evb::experts {

/// Writes the acting part of an agent (observation normaliser and policy, rl::Agent::SaveActor)
/// to path atomically, framed as magic "EVBACTOR", format version, payload length, payload and an
/// FNV-1a checksum of everything before it.
void SaveActorFile(const std::string& path, const rl::Agent& agent);

/// Reads what SaveActorFile wrote (the value function is left empty). Throws InputError naming the
/// file and the problem: unreadable, not an actor file, another version, truncated, corrupted.
rl::Agent LoadActorFile(const std::string& path);

}  // namespace evb::experts
