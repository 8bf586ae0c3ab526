#pragma once

#include <cstddef>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

namespace evb::client {

/// Vectors kept for reuse: a request's rows and its encoding (about 460 KB each at 4096 Hopper
/// rows) take the memory of earlier requests instead of fresh pages. glibc hands the top of its
/// main heap back to the kernel once more than its trim threshold is free, so a caller on the
/// process's main thread (a Python program's, a rollout worker's) could pay the page faults and
/// zeroing of every request's megabyte again: seen with the server of the time as 3.1 ms of the
/// caller's CPU a call at 4096 rows, 0.45-0.50 ms with this pool (docs/protocol.md "Client
/// memory", bench/fresh_server.py, which also says what the server's change did to that state).
///
/// Take and Give from any thread. At most `keep` vectors are kept; Give drops the others.
template <typename T>
class VectorPool {
 public:
  explicit VectorPool(size_t keep) : keep_(keep) {}
  VectorPool(const VectorPool&) = delete;
  VectorPool& operator=(const VectorPool&) = delete;

  /// A kept vector (empty, with the largest capacity kept), or a new one.
  std::vector<T> Take() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (free_.empty()) return {};
    std::vector<T> v = std::move(free_.back());
    free_.pop_back();
    v.clear();
    return v;
  }
  /// Keeps v's memory for a later Take (the largest ones, up to keep).
  void Give(std::vector<T>&& v) {
    if (v.capacity() == 0) return;
    std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(std::move(v));
    // ascending capacity: Take hands out the largest, the smallest goes when over keep
    for (size_t k = free_.size() - 1; k > 0 && free_[k].capacity() < free_[k - 1].capacity(); --k)
      std::swap(free_[k], free_[k - 1]);
    if (free_.size() > keep_) free_.erase(free_.begin());
  }
  size_t kept() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return free_.size();
  }

 private:
  const size_t keep_;
  mutable std::mutex mutex_;
  std::vector<std::vector<T>> free_;  // ascending capacity
};

/// v shared, and given back to pool when its last reference goes (dropped if the pool is gone).
template <typename T>
std::shared_ptr<std::vector<T>> ShareFromPool(std::vector<T>&& v, const std::shared_ptr<VectorPool<T>>& pool) {
  std::weak_ptr<VectorPool<T>> owner = pool;
  return std::shared_ptr<std::vector<T>>(new std::vector<T>(std::move(v)), [owner](std::vector<T>* p) {
    if (auto alive = owner.lock()) alive->Give(std::move(*p));
    delete p;
  });
}

}  // namespace evb::client
