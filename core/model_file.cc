#include "core/model_file.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>

#include "core/base/check.h"
#include "core/io/npy.h"

namespace evb {

void SaveModel(const std::string& path, const RewardModel& model) {
  const std::vector<uint8_t> bytes = model.Serialize();
  WriteFileAtomically(path, std::string(bytes.begin(), bytes.end()));
}

RewardModel LoadModel(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open model file: " + std::strerror(errno));
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path + ": read error");
  try {
    return RewardModel::Deserialize(bytes);
  } catch (const FormatError& e) {
    throw InputError(path + ": " + e.what());
  }
}

}  // namespace evb
