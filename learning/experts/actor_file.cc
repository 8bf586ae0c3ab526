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
constexpr size_t kHeaderBytes = 8 + 4 + 8;  // magic, version, payload length
constexpr size_t kChecksumBytes = 8;

rl::Agent Parse(const std::vector<uint8_t>& bytes) {
  // frame checks before any parsing
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kMagic, 8) != 0)
    throw FormatError("not an EVB actor file (bad magic)");
  if (bytes.size() < kHeaderBytes + kChecksumBytes) throw FormatError("truncated: shorter than the header");
  ByteReader header(bytes.data(), kHeaderBytes);
  header.Get<uint64_t>();
  const auto version = header.Get<uint32_t>();
  if (version != kFormatVersion)
    throw FormatError("actor format version " + std::to_string(version) +
                      " is not supported (this build reads " + std::to_string(kFormatVersion) + ")");
  const auto length = header.Get<uint64_t>();
  if (bytes.size() != kHeaderBytes + length + kChecksumBytes)
    throw FormatError("truncated or padded: the header announces " + std::to_string(length) +
                      " payload bytes");
  uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + kHeaderBytes + length, 8);
  if (stored != Fnv1a64(bytes.data(), kHeaderBytes + length))
    throw FormatError("corrupted: checksum mismatch");
  // the actor itself
  ByteReader in(bytes.data() + kHeaderBytes, length);
  rl::Agent agent = rl::Agent::LoadActor(in);
  in.ExpectEnd();
  return agent;
}

}  // namespace

void SaveActorFile(const std::string& path, const rl::Agent& agent) {
  ByteWriter payload;
  agent.SaveActor(payload);
  // frame: magic, version, length, payload, checksum
  ByteWriter file;
  for (char c : kMagic) file.Put<uint8_t>(static_cast<uint8_t>(c));
  file.Put<uint32_t>(kFormatVersion);
  file.Put<uint64_t>(payload.bytes().size());
  auto& bytes = file.mutable_bytes();
  bytes.insert(bytes.end(), payload.bytes().begin(), payload.bytes().end());
  file.Put<uint64_t>(Fnv1a64(bytes.data(), bytes.size()));
  WriteFileAtomically(path, std::string(file.bytes().begin(), file.bytes().end()));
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
