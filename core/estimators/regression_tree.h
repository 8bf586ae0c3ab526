#pragma once

#include <cstdint>
#include <vector>

#include "core/base/random.h"
#include "core/base/serialize.h"
#include "core/base/types.h"

namespace evb {

/// Growth limits of one CART regression tree.
struct TreeParams {
  /// Smallest in-bag weight (bootstrap draws, duplicates counted) a leaf may hold.
  int min_leaf = 5;
  /// Features tried per split (drawn without replacement; constant features do not count).
  int features_per_split = 1;
  /// Deepest level a node may sit at (root = 0); 0 = unlimited.
  int max_depth = 0;
};

/// A CART regression tree grown by weighted variance reduction, stored as flat node arrays.
///
/// Fit takes the training rows, their responses and one non-negative weight per row (the
/// bootstrap in-bag counts N_bi), so the tree sees exactly the sample the counts describe: a row
/// with count 3 counts three times in every node mean and size, a row with count 0 is unused.
/// Node 0 is the root; an internal node i sends x to left_[i] when x[feature_[i]] <= threshold_[i]
/// and to right_[i] otherwise; children always have larger indices than their parent, so a walk
/// ends in at most nodes() steps. A leaf has feature -1 and children -1; value_ holds the
/// weighted mean of the in-bag responses in each node (the prediction at leaves).
///
/// Threading: Fit and Load are not thread-safe; Predict and every const method are.
class RegressionTree {
 public:
  /// Feature and child index of a leaf.
  static constexpr int32_t kLeaf = -1;

  /// Grows the tree on rows (N x d) with responses y (N) and weights counts (N, >= 0, some > 0);
  /// rng draws the feature subsets.
  void Fit(RowsRef rows, const Vector& y, const std::vector<int32_t>& counts,
           const TreeParams& params, std::mt19937_64& rng);

  /// Index of the leaf that row (dim() values) falls into.
  int32_t Leaf(const double* row) const {
    int32_t node = 0;
    while (feature_[node] != kLeaf) {
      node = row[feature_[node]] <= threshold_[node] ? left_[node] : right_[node];
    }
    return node;
  }
  /// The tree's prediction T(x): the leaf's weighted mean response.
  double Predict(const double* row) const { return value_[Leaf(row)]; }

  /// Number of nodes (internal and leaves); 0 before Fit or Load.
  int32_t nodes() const { return static_cast<int32_t>(feature_.size()); }
  /// Number of leaves.
  int32_t leaves() const;
  /// Depth of the deepest leaf (a single-leaf tree has depth 0).
  int depth() const;
  /// Bytes held by the flat node arrays.
  int64_t bytes() const;

  /// The flat node arrays (see the class comment).
  const std::vector<int32_t>& feature() const { return feature_; }
  const std::vector<double>& threshold() const { return threshold_; }
  const std::vector<int32_t>& left() const { return left_; }
  const std::vector<int32_t>& right() const { return right_; }
  const std::vector<double>& value() const { return value_; }

  /// Writes the node arrays.
  void Save(ByteWriter& out) const;
  /// Reads node arrays written by Save for rows of dimension dim; throws FormatError unless the
  /// arrays agree in size, every feature is in [0, dim), every child index is larger than its
  /// parent's and below nodes(), and every value is finite.
  void Load(ByteReader& in, int dim);

 private:
  std::vector<int32_t> feature_;
  std::vector<double> threshold_;
  std::vector<int32_t> left_;
  std::vector<int32_t> right_;
  std::vector<double> value_;
};

}  // namespace evb
