// Force-included into every translation unit of an AVX-512 build with GCC before 12.3 (see
// CMakeLists.txt). GCC 12.2's AVX-512 intrinsics make their "don't care" operand with
// `__m512i __Y = __Y;` (_mm512_undefined_epi32 and its float and double twins) and then report
// it as used, or maybe used, uninitialized wherever Eigen inlines them. Including the intrinsics
// first, with both warnings ignored, places their definitions in an ignored region; the include
// guard makes every later include a no-op, and both warnings stay on for the project's own code.
#pragma once
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop
