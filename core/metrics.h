#pragma once

#include <vector>

#include "core/base/types.h"

namespace evb {

/// Area under the ROC curve for separating positives from negatives by score (higher score =
/// more positive); ties count one half. Mann-Whitney U / (n_pos * n_neg).
double Auc(const Vector& positive_scores, const Vector& negative_scores);

/// Linear-interpolated quantile q in [0, 1] of the values (NumPy's default rule).
double Quantile(Vector values, double q);

}  // namespace evb
