#pragma once

#include <Eigen/Dense>

namespace evb {

/// Row-major dense matrix: one state-action row per matrix row, as the wire and .npy carry them.
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
/// Column-major dense matrix for factors and Gram matrices.
using Matrix = Eigen::MatrixXd;
using Vector = Eigen::VectorXd;
/// A read-only view of a batch of rows (a Map over a request buffer binds without a copy).
using RowsRef = Eigen::Ref<const RowMatrix>;
/// The same in float32: the float32 scoring kernels' matrices and float32 rows on the wire.
using RowMatrixF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MatrixF = Eigen::MatrixXf;

}  // namespace evb
