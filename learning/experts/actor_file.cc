#include "learning/experts/actor_file.h"

#include <cstring>
#include <fstream>
#include <iterator>
#include <vector>

#include "core/base/check.h"
#include "core/base/serialize.h"
#include "core/io/npy.h"

namespace evb::experts {

namespace {

constexpr char kMagic[8] = {'E', 'V', 'B', 'A', 'C', 'T', 'O', 'R'};
constexpr uint32_t kFormatVersion = 1;

rl::Agent Parse(const std::vector<uint8_t>& bytes) {
  // frame checks before any parsing (this format has no reserved header word)
  const FramePayload frame = ReadFrame(bytes, kMagic, "actor file", kFormatVersion, "", /*reserved_word=*/false);
  // the actor itself
  ByteReader in(frame.data, frame.size);
  rl::Agent agent = rl::Agent::LoadActor(in);
  in.ExpectEnd();
  return agent;
}

}  // namespace

void SaveActorFile(const std::string& path, const rl::Agent& agent) {
  ByteWriter payload;
  agent.SaveActor(payload);
  const std::vector<uint8_t> file = FrameWithChecksum(kMagic, kFormatVersion, payload.bytes(), /*reserved_word=*/false);
  WriteFileAtomically(path, std::string(file.begin(), file.end()));
}

rl::Agent LoadActorFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EVB_THROW_UNLESS(in, "cannot open the actor file " << path << " (train_expert writes DIR/expert.actor)");
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  try {
    return Parse(bytes);
  } catch (const FormatError& e) {
    throw InputError("actor file " + path + ": " + e.what());
  }
}

}  // namespace evb::experts
