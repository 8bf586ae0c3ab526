#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/model.h"

namespace evb::server {

/// The named models a server holds. Lookups hand out shared pointers, so a reload swaps a
/// model atomically while requests already scoring keep the old one alive until they finish.
///
/// Threading: every method is safe for concurrent callers.
class ModelStore {
 public:
  /// Loads NAME=PATH from disk; throws InputError naming the file and the problem (the store
  /// is unchanged then).
  void Load(const std::string& name, const std::string& path);
  /// Re-reads every model from its path; a model whose file is now bad keeps its old version.
  /// Returns one message per model that failed (empty: all reloaded).
  std::vector<std::string> ReloadAll();
  /// The model of that name, or nullptr.
  std::shared_ptr<const RewardModel> Find(const std::string& name) const;
  /// Names in order.
  std::vector<std::string> Names() const;

  /// One held model: its current version and how many times it has been loaded.
  struct Held {
    std::string name;
    std::string path;
    std::shared_ptr<const RewardModel> model;
    int loads = 0;
  };
  /// Every model, in name order.
  std::vector<Held> Snapshot() const;

 private:
  struct Entry {
    std::string path;
    std::shared_ptr<const RewardModel> model;
    int loads = 0;
  };
  mutable std::mutex mutex_;
  std::map<std::string, Entry> entries_;
};

}  // namespace evb::server
