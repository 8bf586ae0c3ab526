#include "core/estimators/regression_tree.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "core/base/check.h"

namespace evb {

namespace {

// a node is pure (never split) when its weighted spread is below this fraction of sum c*y^2:
// rounding alone leaves a relative spread of ~eps^2 = 5e-32, real spread is far above 1e-24
constexpr double kPureSpread = 1e-24;
// a split must remove more than this fraction of the node's weighted sum of squares; the
// rounding error of the centred gain is ~eps times the sum of squares
constexpr double kMinRelativeGain = 1e-12;

// a split point strictly between two sorted distinct values a < b: x <= t goes left
double Midpoint(double a, double b) {
  const double t = 0.5 * a + 0.5 * b;
  return (t >= a && t < b) ? t : a;
}

struct Task {
  int32_t node;
  int32_t begin;
  int32_t end;
  int depth;
};

}  // namespace

void RegressionTree::Fit(RowsRef rows, const Vector& y, const std::vector<int32_t>& counts,
                         const TreeParams& params, std::mt19937_64& rng) {
  const Eigen::Index n = rows.rows();
  const int d = static_cast<int>(rows.cols());
  EVB_DEMAND(n > 0 && d > 0 && y.size() == n && static_cast<Eigen::Index>(counts.size()) == n);
  EVB_DEMAND(n <= std::numeric_limits<int32_t>::max() / 2);
  EVB_DEMAND(params.min_leaf >= 1 && params.features_per_split >= 1 &&
             params.features_per_split <= d && params.max_depth >= 0);

  // in-bag rows: the only rows the tree sees, each with its multiplicity
  std::vector<int32_t> index;
  for (Eigen::Index i = 0; i < n; ++i) {
    EVB_DEMAND(counts[i] >= 0);
    if (counts[i] > 0) index.push_back(static_cast<int32_t>(i));
  }
  EVB_DEMAND(!index.empty());

  feature_.assign(1, kLeaf);
  threshold_.assign(1, 0.0);
  left_.assign(1, kLeaf);
  right_.assign(1, kLeaf);
  value_.assign(1, 0.0);

  std::vector<Task> stack{{0, 0, static_cast<int32_t>(index.size()), 0}};
  std::vector<std::pair<double, int32_t>> sorted;
  std::vector<int> order(d);
  for (int j = 0; j < d; ++j) order[j] = j;
  const double min_leaf = params.min_leaf;

  while (!stack.empty()) {
    const Task task = stack.back();
    stack.pop_back();

    // node totals: weight W, mean, centred weighted sum of squares SS
    double w_total = 0.0, s_total = 0.0, sq_total = 0.0;
    for (int32_t k = task.begin; k < task.end; ++k) {
      const int32_t i = index[k];
      w_total += counts[i];
      s_total += counts[i] * y[i];
      sq_total += counts[i] * y[i] * y[i];
    }
    const double mean = s_total / w_total;
    double ss = 0.0, s_centred = 0.0;
    for (int32_t k = task.begin; k < task.end; ++k) {
      const int32_t i = index[k];
      ss += counts[i] * (y[i] - mean) * (y[i] - mean);
      s_centred += counts[i] * (y[i] - mean);
    }
    value_[task.node] = mean;

    const bool too_small = w_total < 2.0 * min_leaf;
    const bool too_deep = params.max_depth > 0 && task.depth >= params.max_depth;
    const bool pure = ss <= kPureSpread * sq_total;
    if (too_small || too_deep || pure) continue;

    // best split over a random feature subset: max of SL^2/WL + SR^2/WR on centred responses
    // (the weighted variance reduction), both sides holding at least min_leaf draws
    double best_gain = kMinRelativeGain * ss;
    int best_feature = kLeaf;
    double best_threshold = 0.0;
    int tried = 0;
    const int32_t len = task.end - task.begin;
    for (int j = 0; j < d && tried < params.features_per_split; ++j) {
      std::swap(order[j], order[j + UniformBelow(rng, d - j)]);
      const int f = order[j];
      sorted.resize(len);
      for (int32_t k = 0; k < len; ++k) {
        const int32_t i = index[task.begin + k];
        sorted[k] = {rows(i, f), i};
      }
      std::sort(sorted.begin(), sorted.end());
      if (sorted.front().first == sorted.back().first) continue;  // constant here: not a try
      ++tried;
      double w_left = 0.0, s_left = 0.0;
      for (int32_t k = 0; k + 1 < len; ++k) {
        const int32_t i = sorted[k].second;
        w_left += counts[i];
        s_left += counts[i] * (y[i] - mean);
        if (sorted[k].first == sorted[k + 1].first || w_left < min_leaf) continue;
        const double w_right = w_total - w_left;
        if (w_right < min_leaf) break;
        const double s_right = s_centred - s_left;
        const double gain = s_left * s_left / w_left + s_right * s_right / w_right -
                            s_centred * s_centred / w_total;
        if (gain > best_gain) {
          best_gain = gain;
          best_feature = f;
          best_threshold = Midpoint(sorted[k].first, sorted[k + 1].first);
        }
      }
    }
    if (best_feature == kLeaf) continue;

    // split: partition the node's rows, children get the next two indices (> parent)
    const auto mid = std::partition(index.begin() + task.begin, index.begin() + task.end,
                                    [&](int32_t i) { return rows(i, best_feature) <= best_threshold; });
    const auto split = static_cast<int32_t>(mid - index.begin());
    EVB_DEMAND(split > task.begin && split < task.end);
    const int32_t left = nodes(), right = nodes() + 1;
    feature_[task.node] = best_feature;
    threshold_[task.node] = best_threshold;
    left_[task.node] = left;
    right_[task.node] = right;
    for (int c = 0; c < 2; ++c) {
      feature_.push_back(kLeaf);
      threshold_.push_back(0.0);
      left_.push_back(kLeaf);
      right_.push_back(kLeaf);
      value_.push_back(0.0);
    }
    stack.push_back({right, split, task.end, task.depth + 1});
    stack.push_back({left, task.begin, split, task.depth + 1});
  }
}

int32_t RegressionTree::leaves() const {
  return static_cast<int32_t>(std::count(feature_.begin(), feature_.end(), kLeaf));
}

int RegressionTree::depth() const {
  // children have larger indices than parents: one forward pass assigns every depth
  std::vector<int> level(feature_.size(), 0);
  int deepest = 0;
  for (size_t i = 0; i < feature_.size(); ++i) {
    deepest = std::max(deepest, level[i]);
    if (feature_[i] != kLeaf) {
      level[left_[i]] = level[i] + 1;
      level[right_[i]] = level[i] + 1;
    }
  }
  return deepest;
}

int64_t RegressionTree::bytes() const {
  return static_cast<int64_t>(feature_.size()) *
         static_cast<int64_t>(3 * sizeof(int32_t) + 2 * sizeof(double));
}

void RegressionTree::Save(ByteWriter& out) const {
  out.PutInts(feature_);
  out.PutDoubles(threshold_);
  out.PutInts(left_);
  out.PutInts(right_);
  out.PutDoubles(value_);
}

void RegressionTree::Load(ByteReader& in, int dim) {
  std::vector<int32_t> feature = in.GetInts();
  std::vector<double> threshold = in.GetDoubles();
  std::vector<int32_t> left = in.GetInts();
  std::vector<int32_t> right = in.GetInts();
  std::vector<double> value = in.GetDoubles();
  const size_t n = feature.size();
  if (n == 0 || threshold.size() != n || left.size() != n || right.size() != n ||
      value.size() != n || n > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
    throw FormatError("corrupt tree: node arrays of sizes " + std::to_string(feature.size()) + ", " +
                      std::to_string(threshold.size()) + ", " + std::to_string(left.size()) + ", " +
                      std::to_string(right.size()) + ", " + std::to_string(value.size()));
  }
  // every walk must stay in bounds and terminate: children strictly after their parent
  const auto count = static_cast<int64_t>(n);
  for (int64_t i = 0; i < count; ++i) {
    const std::string at = "corrupt tree: node " + std::to_string(i) + " ";
    if (!std::isfinite(value[i])) throw FormatError(at + "has a non-finite value");
    if (feature[i] == kLeaf) {
      if (left[i] != kLeaf || right[i] != kLeaf) throw FormatError(at + "is a leaf with children");
      continue;
    }
    if (feature[i] < 0 || feature[i] >= dim) {
      throw FormatError(at + "splits on feature " + std::to_string(feature[i]) + " of " +
                        std::to_string(dim));
    }
    if (left[i] <= i || left[i] >= count || right[i] <= i || right[i] >= count) {
      throw FormatError(at + "has children " + std::to_string(left[i]) + ", " +
                        std::to_string(right[i]) + " outside (" + std::to_string(i) + ", " +
                        std::to_string(count) + ")");
    }
    if (!std::isfinite(threshold[i])) throw FormatError(at + "has a non-finite threshold");
  }
  feature_ = std::move(feature);
  threshold_ = std::move(threshold);
  left_ = std::move(left);
  right_ = std::move(right);
  value_ = std::move(value);
}

}  // namespace evb
