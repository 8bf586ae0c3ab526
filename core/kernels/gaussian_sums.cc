#include "core/kernels/gaussian_sums.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numbers>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "core/base/check.h"
#include "core/kernels/exp2_reduced.h"

namespace evb::kernels {

namespace {

constexpr int kLanes = 16;                   // reference rows per panel: one vector of floats
constexpr int kGroup = 4;                    // queries per pass over the panels
constexpr Eigen::Index kFlushPanels = 32;    // panels summed in float before the double lanes
constexpr float kPadCoordinate = 1e15f;      // the padding rows: |u - r|^2 ~ 1e30, a term of 0
constexpr float kPortableMinExponent = -126.0f;  // 2^-126 is the smallest normal float
constexpr float kScalefMinExponent = -200.0f;    // vscalefps underflows 2^-200 to exactly 0

using V = float __attribute__((vector_size(kLanes * sizeof(float))));
using VI = int32_t __attribute__((vector_size(kLanes * sizeof(int32_t))));
using VD = double __attribute__((vector_size(kLanes / 2 * sizeof(double))));

inline V Load(const float* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

inline V Splat(float x) { return V{} + x; }

// 2^e for e <= 0, lane by lane: 2^round(e) 2^f with f = e - round(e) in [-1/2, 1/2]
template <bool kAvx512>
inline V Exp2(V e) {
#if defined(__AVX512F__)
  if constexpr (kAvx512) {
    // the floor as one vmaxps (a vector ?: is a compare and a blend here, 13% of the kernel);
    // e second, so a NaN passes through
    e = reinterpret_cast<V>(_mm512_max_ps(_mm512_set1_ps(kScalefMinExponent), reinterpret_cast<__m512>(e)));
    const V n = reinterpret_cast<V>(_mm512_roundscale_ps(reinterpret_cast<__m512>(e), _MM_FROUND_TO_NEAREST_INT));
    const V p = Exp2Reduced(e - n);
    return reinterpret_cast<V>(_mm512_scalef_ps(reinterpret_cast<__m512>(p), reinterpret_cast<__m512>(n)));
  }
#endif
  // the shifter trick: e + 1.5 2^23 rounds e to an integer in the low mantissa bits, which are
  // then added to the polynomial's exponent bits (n >= -126 keeps the result normal)
  const V lo = Splat(kPortableMinExponent);
  e = e < lo ? lo : e;
  const V shifter = Splat(0x1.8p23f);
  const V t = e + shifter;
  const V n = t - shifter;
  const V p = Exp2Reduced(e - n);
  return reinterpret_cast<V>(reinterpret_cast<VI>(p) + (reinterpret_cast<VI>(t) << 23));
}

}  // namespace

GaussianSums::GaussianSums(const Eigen::Ref<const RowMatrix>& ref)
    : n_(ref.rows()), k_(ref.cols()), panels_((ref.rows() + kLanes - 1) / kLanes) {
  EVB_DEMAND(k_ > 0);
  // each term 2^E with E = -|s u - s r|^2, s^2 = log2(e) / 2: exp(-|u - r|^2 / 2)
  const double s = std::sqrt(0.5 * std::numbers::log2e);
  data_.assign(static_cast<size_t>(panels_ * k_ * kLanes), kPadCoordinate);
  for (Eigen::Index i = 0; i < n_; ++i) {
    float* panel = data_.data() + (i / kLanes) * k_ * kLanes;
    for (Eigen::Index k = 0; k < k_; ++k) panel[k * kLanes + i % kLanes] = static_cast<float>(s * ref(i, k));
  }
}

namespace {

// the sums of Q queries (q: Q x k floats, scaled) over every panel; K = k known at compile
// time, or 0 for any k. Every query's terms are the same instructions in the same order for any
// Q, so a query's sum does not depend on its group.
template <bool kAvx512, int Q, int K>
void GroupSums(const float* data, Eigen::Index panels, Eigen::Index k, const float* q, double* out) {
  const Eigen::Index kc = K > 0 ? K : k;
  VD lo[Q], hi[Q];  // the double lanes: 0-7 and 8-15
#pragma GCC unroll 4
  for (int g = 0; g < Q; ++g) lo[g] = VD{}, hi[g] = VD{};
  for (Eigen::Index first = 0; first < panels; first += kFlushPanels) {
    const Eigen::Index last = std::min(panels, first + kFlushPanels);
    V acc[Q];
#pragma GCC unroll 4
    for (int g = 0; g < Q; ++g) acc[g] = V{};
    for (Eigen::Index p = first; p < last; ++p) {
      const float* panel = data + p * kc * kLanes;
#pragma GCC unroll 4
      for (int g = 0; g < Q; ++g) {
        const float* qg = q + g * kc;
        V e{};
#pragma GCC unroll 8
        for (Eigen::Index c = 0; c < kc; ++c) {
          const V d = Load(panel + c * kLanes) - qg[c];
          e -= d * d;
        }
        acc[g] += Exp2<kAvx512>(e);
      }
    }
#pragma GCC unroll 4
    for (int g = 0; g < Q; ++g) {
      lo[g] += __builtin_convertvector(__builtin_shufflevector(acc[g], acc[g], 0, 1, 2, 3, 4, 5, 6, 7), VD);
      hi[g] += __builtin_convertvector(__builtin_shufflevector(acc[g], acc[g], 8, 9, 10, 11, 12, 13, 14, 15), VD);
    }
  }
  for (int g = 0; g < Q; ++g) {
    double sum = 0.0;
    for (int l = 0; l < kLanes / 2; ++l) sum += lo[g][l];
    for (int l = 0; l < kLanes / 2; ++l) sum += hi[g][l];
    out[g] = sum;
  }
}

template <bool kAvx512, int K>
void GroupSumsOf(int group, const float* data, Eigen::Index panels, Eigen::Index k, const float* q, double* out) {
  switch (group) {
    case 1:
      return GroupSums<kAvx512, 1, K>(data, panels, k, q, out);
    case 2:
      return GroupSums<kAvx512, 2, K>(data, panels, k, q, out);
    case 3:
      return GroupSums<kAvx512, 3, K>(data, panels, k, q, out);
    default:
      return GroupSums<kAvx512, kGroup, K>(data, panels, k, q, out);
  }
}

}  // namespace

template <bool kAvx512>
void GaussianSums::ApplyWith(const Eigen::Ref<const RowMatrix>& u, double* out) const {
  EVB_DEMAND(u.cols() == k_);
  const Eigen::Index b = u.rows();
  const double s = std::sqrt(0.5 * std::numbers::log2e);
  std::vector<float> q(static_cast<size_t>(kGroup * k_));
  for (Eigen::Index first = 0; first < b; first += kGroup) {
    const int group = static_cast<int>(std::min<Eigen::Index>(kGroup, b - first));
    for (int g = 0; g < group; ++g)
      for (Eigen::Index c = 0; c < k_; ++c) q[static_cast<size_t>(g * k_ + c)] = static_cast<float>(s * u(first + g, c));
    double* o = out + first;
    // the column counts of the KDE's usual projections unrolled (5 components: 1.3x the general
    // loop); any other by the general loop
    switch (k_) {
      case 3:
        GroupSumsOf<kAvx512, 3>(group, data_.data(), panels_, k_, q.data(), o);
        break;
      case 5:
        GroupSumsOf<kAvx512, 5>(group, data_.data(), panels_, k_, q.data(), o);
        break;
      default:
        GroupSumsOf<kAvx512, 0>(group, data_.data(), panels_, k_, q.data(), o);
        break;
    }
  }
}

void GaussianSums::Apply(const Eigen::Ref<const RowMatrix>& u, double* out) const {
#if defined(__AVX512F__)
  ApplyWith<true>(u, out);
#else
  ApplyWith<false>(u, out);
#endif
}

void GaussianSums::ApplyPortable(const Eigen::Ref<const RowMatrix>& u, double* out) const {
  ApplyWith<false>(u, out);
}

}  // namespace evb::kernels
