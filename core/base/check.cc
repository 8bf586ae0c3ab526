#include "core/base/check.h"

#include <cstdio>
#include <cstdlib>

namespace evb::internal {

void AbortOnBrokenInvariant(const char* condition, const char* file, int line) {
  std::fprintf(stderr, "evb: internal invariant failed: %s at %s:%d\n", condition, file, line);
  std::abort();
}

}  // namespace evb::internal
