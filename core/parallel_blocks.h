#pragma once

#include <algorithm>

#include <Eigen/Core>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace evb {

/// Calls body(begin, length) for consecutive blocks of `block` rows covering [0, n), in
/// parallel on TBB when there is more than one block. The partition depends only on n and
/// block, so every caller that uses the same block size sees the same blocks (and bits).
template <typename Body>
void ForEachBlock(Eigen::Index n, Eigen::Index block, const Body& body) {
  if (n <= block) {
    body(Eigen::Index{0}, n);
    return;
  }
  const Eigen::Index blocks = (n + block - 1) / block;
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, blocks, 1),
                    [&](const tbb::blocked_range<Eigen::Index>& r) {
                      for (Eigen::Index b = r.begin(); b != r.end(); ++b) {
                        const Eigen::Index begin = b * block;
                        body(begin, std::min(block, n - begin));
                      }
                    });
}

}  // namespace evb
