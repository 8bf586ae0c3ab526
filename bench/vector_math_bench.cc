// Vectorised cos and exp, the transcendental functions of the scoring kernels: the project's
// FastCos / FastExp (core/fast_math.h, inline, vectorised by GCC inside the kernels' loops) against
// SLEEF's AVX2 functions (Debian libsleef-dev, through its dispatcher) and the C library's scalar
// ones, on the arguments the kernels see: cos of the random-feature phases (|x| <= 50 here) and
// exp of KDE's negative scaled distances ([-40, 0]). Each variant's error against std::cos /
// std::exp in long double is measured on the same arguments before it is timed; a variant beyond
// the accuracy its kernel needs (cos: 2e-15 absolute in double, 4e-7 in float; exp: 1e-14
// relative in double, 3e-7 in float) is reported as an error, not timed. bench/run.sh runs it;
// bench/report.py tabulates it in bench/RESULTS.md ("Vectorised cos and exp").
//
//   build/bin/vector_math_bench [Google Benchmark flags]
//
// exits 1 when a variant misses its accuracy (ctest vector_math_bench_smoke). items_per_second is values per second, one thread; the 16384 arguments and results fit in L2,
// so the figures are the functions' compute cost, not memory traffic.

#include <benchmark/benchmark.h>
#include <immintrin.h>
#include <sleef.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/base/random.h"
#include "core/fast_math.h"

namespace evb {
namespace {

bool g_inaccurate = false;  // a variant missed its accuracy: the exit status says so
constexpr size_t kValues = 16384;

template <typename Scalar>
std::vector<Scalar> Arguments(double lo, double hi) {
  Rng rng(7);
  std::vector<Scalar> x(kValues);
  for (auto& v : x) v = static_cast<Scalar>(Uniform(rng, lo, hi));
  return x;
}

// the functions compared, each filling out from in (n a multiple of 8): an inline scalar function
// in a loop GCC vectorises, or a SLEEF vector function over 4 doubles / 8 floats at a time
template <typename Scalar, Scalar (*F)(Scalar)>
void Loop(const Scalar* in, Scalar* out, size_t n) {
  for (size_t i = 0; i < n; ++i) out[i] = F(in[i]);
}
// SLEEF's functions as types (a vector type in a template argument would lose its attributes)
struct SleefCosU35D {
  static __m256d Apply(__m256d x) { return Sleef_cosd4_u35(x); }
};
struct SleefCosU10D {
  static __m256d Apply(__m256d x) { return Sleef_cosd4_u10(x); }
};
struct SleefExpU10D {
  static __m256d Apply(__m256d x) { return Sleef_expd4_u10(x); }
};
struct SleefCosU35F {
  static __m256 Apply(__m256 x) { return Sleef_cosf8_u35(x); }
};
struct SleefCosU10F {
  static __m256 Apply(__m256 x) { return Sleef_cosf8_u10(x); }
};
struct SleefExpU10F {
  static __m256 Apply(__m256 x) { return Sleef_expf8_u10(x); }
};
template <typename Op>
void SleefLoop(const double* in, double* out, size_t n) {
  for (size_t i = 0; i < n; i += 4) _mm256_storeu_pd(out + i, Op::Apply(_mm256_loadu_pd(in + i)));
}
template <typename Op>
void SleefLoop(const float* in, float* out, size_t n) {
  for (size_t i = 0; i < n; i += 8) _mm256_storeu_ps(out + i, Op::Apply(_mm256_loadu_ps(in + i)));
}
// the C library's (named wrappers: the standard functions are overloaded, not addressable)
double StdCos(double x) { return std::cos(x); }
float StdCos(float x) { return std::cos(x); }
double StdExp(double x) { return std::exp(x); }
float StdExp(float x) { return std::exp(x); }

using CosD = void (*)(const double*, double*, size_t);
using CosF = void (*)(const float*, float*, size_t);

enum class Fn { kCos, kExp };

// the largest error of f's results against the long double function: absolute for cos,
// relative for exp
template <typename Scalar>
double MaxError(const std::vector<Scalar>& x, const std::vector<Scalar>& y, Fn fn) {
  double worst = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const long double arg = x[i];
    const long double exact = fn == Fn::kCos ? std::cos(arg) : std::exp(arg);
    long double e = std::fabs(static_cast<long double>(y[i]) - exact);
    if (fn == Fn::kExp) e /= exact;
    worst = std::max(worst, static_cast<double>(e));
  }
  return worst;
}

template <typename Scalar>
void BM_Function(benchmark::State& state, void (*f)(const Scalar*, Scalar*, size_t), Fn fn) {
  const std::vector<Scalar> x = fn == Fn::kCos ? Arguments<Scalar>(-50, 50) : Arguments<Scalar>(-40, 0);
  std::vector<Scalar> y(x.size());
  f(x.data(), y.data(), x.size());
  const double error = MaxError(x, y, fn);
  const double allowed = sizeof(Scalar) == 8 ? (fn == Fn::kExp ? 1e-14 : 2e-15) : (fn == Fn::kExp ? 3e-7 : 4e-7);
  if (!(error <= allowed)) {
    g_inaccurate = true;
    state.SkipWithError(("error " + std::to_string(error) + " above " + std::to_string(allowed)).c_str());
    return;
  }
  for (auto _ : state) {
    f(x.data(), y.data(), x.size());
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(x.size()));
  state.counters["max_error"] = error;
}

void Register() {
  // each function in both widths (BM_<fn>_<variant>F64 and ...F32), where it has them
  struct Row {
    const char* fn_name;
    const char* variant;
    Fn fn;
    CosD f64;
    CosF f32;
  };
  for (const Row& r : {Row{"Cos", "FastCos", Fn::kCos, Loop<double, FastCos>, Loop<float, FastCos>},
                       Row{"Cos", "SleefU35", Fn::kCos, SleefLoop<SleefCosU35D>, SleefLoop<SleefCosU35F>},
                       Row{"Cos", "SleefU10", Fn::kCos, SleefLoop<SleefCosU10D>, SleefLoop<SleefCosU10F>},
                       Row{"Cos", "Std", Fn::kCos, Loop<double, StdCos>, Loop<float, StdCos>},
                       Row{"Exp", "FastExp", Fn::kExp, Loop<double, FastExp>, Loop<float, FastExp>},
                       Row{"Exp", "SleefU10", Fn::kExp, SleefLoop<SleefExpU10D>, SleefLoop<SleefExpU10F>},
                       Row{"Exp", "Std", Fn::kExp, Loop<double, StdExp>, Loop<float, StdExp>}}) {
    const std::string name = std::string("BM_") + r.fn_name + "_" + r.variant;
    benchmark::RegisterBenchmark((name + "F64").c_str(), BM_Function<double>, r.f64, r.fn)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark((name + "F32").c_str(), BM_Function<float>, r.f32, r.fn)
        ->Unit(benchmark::kMicrosecond);
  }
}

}  // namespace
}  // namespace evb

int main(int argc, char** argv) {
  evb::Register();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return evb::g_inaccurate ? 1 : 0;
}
