#include "server/model_store.h"

#include "core/base/check.h"
#include "core/model_file.h"

namespace evb::server {

void ModelStore::Load(const std::string& name, const std::string& path) {
  EVB_THROW_UNLESS(!name.empty(), "a model needs a name: --model NAME=PATH");
  // load outside the lock: a slow disk does not stall lookups
  auto model = std::make_shared<const RewardModel>(LoadModel(path));
  std::lock_guard<std::mutex> lock(mutex_);
  Entry& e = entries_[name];
  e = Entry{path, std::move(model), e.loads + 1};
}

std::vector<std::string> ModelStore::ReloadAll() {
  std::map<std::string, std::string> paths;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [name, e] : entries_) paths[name] = e.path;
  }
  std::vector<std::string> failures;
  for (const auto& [name, path] : paths) {
    try {
      Load(name, path);
    } catch (const std::exception& e) {
      failures.push_back("model " + name + " kept its previous version: " + e.what());
    }
  }
  return failures;
}

std::shared_ptr<const RewardModel> ModelStore::Find(const std::string& name) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = entries_.find(name);
  return it == entries_.end() ? nullptr : it->second.model;
}

std::vector<std::string> ModelStore::Names() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::string> names;
  for (const auto& [name, e] : entries_) names.push_back(name);
  return names;
}

std::vector<ModelStore::Held> ModelStore::Snapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<Held> held;
  for (const auto& [name, e] : entries_) held.push_back(Held{name, e.path, e.model, e.loads});
  return held;
}

}  // namespace evb::server
