#include "learning/sim/model.h"

#include <map>
#include <mutex>
#include <stdexcept>

#include "core/base/check.h"
#include "learning/sim/embedded_models.h"

namespace evb::sim {

namespace {

struct KnownEnvironment {
  const char* env_name;
  const char* file_name;
};
constexpr KnownEnvironment kKnown[] = {
    {"Hopper", "hopper.xml"}, {"Walker2d", "walker2d.xml"}, {"HalfCheetah", "half_cheetah.xml"}};

void ThrowingError(const char* message) { throw std::runtime_error(std::string("MuJoCo error: ") + message); }
// Warnings are counted in mjData::warning; the environments check the counters after each step.
void SilentWarning(const char*) {}

ModelPtr Own(mjModel* m) {
  return ModelPtr(m, [](const mjModel* p) { mj_deleteModel(const_cast<mjModel*>(p)); });
}

}  // namespace

void InstallMujocoHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (mj_version() != mjVERSION_HEADER) {
      throw std::runtime_error("MuJoCo library version " + std::to_string(mj_version()) +
                               " does not match the headers' " + std::to_string(mjVERSION_HEADER));
    }
    if (mju_user_error == nullptr) mju_user_error = ThrowingError;
    if (mju_user_warning == nullptr) mju_user_warning = SilentWarning;
  });
}

std::string WarningName(int warning) {
  switch (warning) {
    case mjWARN_INERTIA:
      return "mjWARN_INERTIA";
    case mjWARN_CONTACTFULL:
      return "mjWARN_CONTACTFULL";
    case mjWARN_CNSTRFULL:
      return "mjWARN_CNSTRFULL";
    case mjWARN_VGEOMFULL:
      return "mjWARN_VGEOMFULL";
    case mjWARN_BADQPOS:
      return "mjWARN_BADQPOS";
    case mjWARN_BADQVEL:
      return "mjWARN_BADQVEL";
    case mjWARN_BADQACC:
      return "mjWARN_BADQACC";
    case mjWARN_BADCTRL:
      return "mjWARN_BADCTRL";
    default:
      return "mjWARN_" + std::to_string(warning);
  }
}

std::string ModelFileName(const std::string& env_name) {
  for (const auto& k : kKnown) {
    if (env_name == k.env_name) return k.file_name;
  }
  std::string valid;
  for (const auto& k : kKnown) valid += std::string(valid.empty() ? "" : ", ") + k.env_name;
  throw InputError("unknown environment '" + env_name + "' (valid: " + valid + ")");
}

std::string ModelXml(const std::string& env_name) {
  const std::string file = ModelFileName(env_name);
  for (const auto& f : internal::EmbeddedModelFiles()) {
    if (f.name == file) return std::string(f.text);
  }
  throw std::logic_error("model file " + file + " was not embedded at build time");
}

ModelPtr CompileModelXml(const std::string& xml, const std::string& label) {
  InstallMujocoHandlers();
  // mjVFS holds fixed arrays of 2000 names of 1000 bytes: far too large for the stack.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const std::string name = "model.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name.c_str(), static_cast<int>(xml.size())) != 0) {
    throw std::runtime_error(label + ": could not make a MuJoCo VFS file");
  }
  const int index = mj_findFileVFS(vfs.get(), name.c_str());
  std::copy(xml.begin(), xml.end(), static_cast<char*>(vfs->filedata[index]));
  char error[1024] = "";
  mjModel* m = mj_loadXML(name.c_str(), vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  if (m == nullptr) throw std::runtime_error(label + ": MuJoCo could not compile the model: " + error);
  return Own(m);
}

ModelPtr LoadModelFile(const std::string& path) {
  InstallMujocoHandlers();
  char error[1024] = "";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, error, sizeof error);
  if (m == nullptr) throw std::runtime_error(path + ": MuJoCo could not compile the model: " + error);
  return Own(m);
}

ModelPtr SharedModel(const std::string& env_name) {
  const std::string file = ModelFileName(env_name);
  static std::mutex mutex;
  static std::map<std::string, ModelPtr> cache;
  std::lock_guard<std::mutex> lock(mutex);
  ModelPtr& slot = cache[file];
  if (!slot) slot = CompileModelXml(ModelXml(env_name), file);
  return slot;
}

}  // namespace evb::sim
