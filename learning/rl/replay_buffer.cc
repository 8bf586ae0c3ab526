#include "learning/rl/replay_buffer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "core/base/check.h"

namespace evb::rl {

namespace {

// "RPLY" little-endian: the record tag written by Save
constexpr uint32_t kReplayTag = 0x594c5052;
constexpr int64_t kMaxCapacity = int64_t{1} << 26;

template <typename M>
void PutRaw(ByteWriter& out, const M& m, Eigen::Index rows) {
  const size_t bytes = static_cast<size_t>(rows * m.cols()) * sizeof(float);
  auto& b = out.mutable_bytes();
  const size_t at = b.size();
  b.resize(at + bytes);
  if (bytes > 0) std::memcpy(b.data() + at, m.data(), bytes);
}

template <typename M>
void GetRaw(ByteReader& in, M& m, Eigen::Index rows) {
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) m(i, j) = in.Get<float>();
}

}  // namespace

ReplayBuffer::ReplayBuffer(int64_t capacity, int obs_dim, int act_dim)
    : capacity_(capacity), obs_dim_(obs_dim), act_dim_(act_dim) {
  EVB_THROW_UNLESS(capacity >= 1 && capacity <= kMaxCapacity,
                   "replay capacity must be in [1, " << kMaxCapacity << "], got " << capacity);
  EVB_THROW_UNLESS(obs_dim >= 1 && act_dim >= 1,
                   "replay widths must be positive, got obs " << obs_dim << " and act " << act_dim);
  obs_.resize(capacity, obs_dim);
  next_obs_.resize(capacity, obs_dim);
  act_.resize(capacity, act_dim);
  reward_.resize(capacity);
  terminal_.resize(capacity);
}

void ReplayBuffer::Add(const Eigen::Ref<const FloatRows>& obs, const Eigen::Ref<const FloatRows>& act,
                       float reward, const Eigen::Ref<const FloatRows>& next_obs, bool terminal) {
  EVB_THROW_UNLESS(capacity_ > 0, "adding to an unsized replay buffer");
  EVB_THROW_UNLESS(obs.rows() == 1 && obs.cols() == obs_dim_ && next_obs.rows() == 1 &&
                       next_obs.cols() == obs_dim_ && act.rows() == 1 && act.cols() == act_dim_,
                   "a transition needs 1 x " << obs_dim_ << " observations and a 1 x " << act_dim_
                                             << " action, got " << obs.cols() << ", " << next_obs.cols()
                                             << " and " << act.cols());
  EVB_THROW_UNLESS(obs.allFinite() && next_obs.allFinite() && act.allFinite() && std::isfinite(reward),
                   "a transition with a non-finite value (reward " << reward << ")");
  obs_.row(next_) = obs;
  act_.row(next_) = act;
  next_obs_.row(next_) = next_obs;
  reward_[next_] = reward;
  terminal_[next_] = terminal ? 1.0f : 0.0f;
  next_ = (next_ + 1) % capacity_;
  size_ = std::min(size_ + 1, capacity_);
  ++added_;
}

void ReplayBuffer::Sample(int n, Rng& rng, ReplayBatch* out) const {
  EVB_THROW_UNLESS(n >= 1, "a replay batch needs at least one row, got " << n);
  out->obs.resize(n, obs_dim_);
  out->next_obs.resize(n, obs_dim_);
  out->act.resize(n, act_dim_);
  out->reward.resize(n);
  out->terminal.resize(n);
  SampleRows(n, rng, out, 0);
}

void ReplayBuffer::SampleRows(int n, Rng& rng, ReplayBatch* out, int first) const {
  EVB_THROW_UNLESS(size_ > 0, "sampling from an empty replay buffer");
  EVB_THROW_UNLESS(n >= 0 && first >= 0 && first + n <= out->obs.rows() && out->obs.rows() == out->act.rows() &&
                       out->obs.rows() == out->next_obs.rows() && out->obs.rows() == out->reward.size() &&
                       out->obs.rows() == out->terminal.size() && out->obs.cols() == obs_dim_ &&
                       out->next_obs.cols() == obs_dim_ && out->act.cols() == act_dim_,
                   "replay rows [" << first << ", " << first + n << ") do not fit a batch of " << out->obs.rows()
                                   << " rows of " << out->obs.cols() << " + " << out->act.cols()
                                   << " columns (this buffer: " << obs_dim_ << " + " << act_dim_ << ")");
  const uint64_t size = static_cast<uint64_t>(size_);
  for (int i = first; i < first + n; ++i) {
    // modulo bias is below size / 2^64: nothing at any capacity this buffer accepts
    const Eigen::Index k = static_cast<Eigen::Index>(rng() % size);
    out->obs.row(i) = obs_.row(k);
    out->act.row(i) = act_.row(k);
    out->next_obs.row(i) = next_obs_.row(k);
    out->reward[i] = reward_[k];
    out->terminal[i] = terminal_[k];
  }
}

void SampleMixed(const ReplayBuffer& first, int first_n, const ReplayBuffer& second, int n, Rng& rng,
                 ReplayBatch* out) {
  EVB_THROW_UNLESS(n >= 1 && first_n >= 0 && first_n <= n,
                   "a mixed replay batch of " << first_n << " of " << n << " rows from the first buffer");
  EVB_THROW_UNLESS(first.obs_dim() == second.obs_dim() && first.act_dim() == second.act_dim(),
                   "mixing replay buffers of different widths");
  out->obs.resize(n, first.obs_dim());
  out->next_obs.resize(n, first.obs_dim());
  out->act.resize(n, first.act_dim());
  out->reward.resize(n);
  out->terminal.resize(n);
  if (first_n > 0) first.SampleRows(first_n, rng, out, 0);
  if (first_n < n) second.SampleRows(n - first_n, rng, out, first_n);
}

void ReplayBuffer::Save(ByteWriter& out) const {
  out.Put<uint32_t>(kReplayTag);
  out.Put<int64_t>(capacity_);
  out.Put<int64_t>(size_);
  out.Put<int64_t>(next_);
  out.Put<int64_t>(added_);
  out.Put<int32_t>(obs_dim_);
  out.Put<int32_t>(act_dim_);
  // the filled rows only (the first size_ rows of the ring)
  PutRaw(out, obs_, size_);
  PutRaw(out, act_, size_);
  PutRaw(out, next_obs_, size_);
  PutRaw(out, reward_, size_);
  PutRaw(out, terminal_, size_);
}

ReplayBuffer ReplayBuffer::Load(ByteReader& in) {
  if (in.Get<uint32_t>() != kReplayTag) throw FormatError("corrupt: replay buffer record tag not found");
  const int64_t capacity = in.Get<int64_t>(), size = in.Get<int64_t>(), next = in.Get<int64_t>(),
                added = in.Get<int64_t>();
  const int32_t obs_dim = in.Get<int32_t>(), act_dim = in.Get<int32_t>();
  if (capacity < 1 || capacity > kMaxCapacity || size < 0 || size > capacity || next < 0 || next >= capacity ||
      added < size || obs_dim < 1 || act_dim < 1 || obs_dim > (1 << 16) || act_dim > (1 << 16))
    throw FormatError("corrupt: replay buffer sizes");
  const uint64_t need = static_cast<uint64_t>(size) * (2 * obs_dim + act_dim + 2) * sizeof(float);
  if (need > in.remaining()) throw FormatError("truncated: replay buffer rows");
  ReplayBuffer b(capacity, obs_dim, act_dim);
  b.size_ = size;
  b.next_ = next;
  b.added_ = added;
  GetRaw(in, b.obs_, size);
  GetRaw(in, b.act_, size);
  GetRaw(in, b.next_obs_, size);
  for (int64_t i = 0; i < size; ++i) b.reward_[i] = in.Get<float>();
  for (int64_t i = 0; i < size; ++i) b.terminal_[i] = in.Get<float>();
  return b;
}

}  // namespace evb::rl
