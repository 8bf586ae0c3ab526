#include "core/metrics.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/base/check.h"

namespace evb {

double Auc(const Vector& positive_scores, const Vector& negative_scores) {
  const Eigen::Index np = positive_scores.size(), nn = negative_scores.size();
  EVB_THROW_UNLESS(np > 0 && nn > 0, "AUC needs positives and negatives, got " << np << " and " << nn);
  // rank all scores together (average ranks for ties), then U = sum of positive ranks - np(np+1)/2
  std::vector<std::pair<double, int>> all;
  all.reserve(np + nn);
  for (Eigen::Index i = 0; i < np; ++i) all.emplace_back(positive_scores[i], 1);
  for (Eigen::Index i = 0; i < nn; ++i) all.emplace_back(negative_scores[i], 0);
  std::sort(all.begin(), all.end(), [](auto& a, auto& b) { return a.first < b.first; });
  double rank_sum = 0.0;
  size_t i = 0;
  while (i < all.size()) {
    size_t j = i;
    while (j + 1 < all.size() && all[j + 1].first == all[i].first) ++j;
    const double avg_rank = 0.5 * (static_cast<double>(i) + static_cast<double>(j)) + 1.0;
    for (size_t k = i; k <= j; ++k)
      if (all[k].second == 1) rank_sum += avg_rank;
    i = j + 1;
  }
  const double u = rank_sum - 0.5 * static_cast<double>(np) * static_cast<double>(np + 1);
  return u / (static_cast<double>(np) * static_cast<double>(nn));
}

double Quantile(Vector values, double q) {
  EVB_THROW_UNLESS(values.size() > 0, "quantile of an empty set");
  EVB_THROW_UNLESS(q >= 0 && q <= 1, "quantile level must be in [0, 1], got " << q);
  std::sort(values.data(), values.data() + values.size());
  const double pos = q * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<Eigen::Index>(std::floor(pos));
  const Eigen::Index hi = std::min<Eigen::Index>(lo + 1, values.size() - 1);
  const double frac = pos - static_cast<double>(lo);
  return values[lo] + frac * (values[hi] - values[lo]);
}

}  // namespace evb
