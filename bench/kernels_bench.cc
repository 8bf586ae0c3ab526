// Kernel benchmarks (issue 6, part 1-2): the scoring rate of every estimator and its main
// options over batch sizes and thread counts; beside it, a dense GEMM of the EVB kernel's main
// product at the same shapes and threads (the machine's limit for those flops); and fitting time
// against the number of expert rows. Rows per second are items_per_second.
//
//   build/bin/kernels_bench [--smoke] [google benchmark flags]
//
// --smoke registers one tiny case per benchmark (ctest runs it that way).
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "core/base/random.h"
#include "core/fit.h"
#include "core/parallel_blocks.h"
#include "core/registry.h"
#include "core/io/npy.h"

namespace evb {
namespace {

bool g_smoke = false;

std::string DataDir() {
  const char* env = std::getenv("EVB_DATA_DIR");
  return env && *env ? env : EVB_BENCH_DATA_DIR;
}

// the bundled Hopper demonstrations, [obs, act]
const RowMatrix& ExpertRows() {
  static const RowMatrix rows = ConcatRows(ReadNpy(DataDir() + "/Hopper-v2.observations.npy"),
                                           ReadNpy(DataDir() + "/Hopper-v2.actions.npy"));
  return rows;
}
constexpr int kObsDim = 11;

// n rows resampled from the expert rows with Gaussian noise (0.1 per standardised unit)
RowMatrix Resampled(Eigen::Index n, uint64_t seed) {
  const RowMatrix& e = ExpertRows();
  const Eigen::RowVectorXd sd =
      ((e.rowwise() - e.colwise().mean()).array().square().colwise().mean()).sqrt().matrix();
  Rng rng(seed);
  RowMatrix out(n, e.cols());
  for (Eigen::Index i = 0; i < n; ++i) {
    out.row(i) = e.row(static_cast<Eigen::Index>(rng() % static_cast<uint64_t>(e.rows())));
    for (Eigen::Index j = 0; j < e.cols(); ++j) out(i, j) += 0.1 * StandardNormal(rng) * sd[j];
  }
  return out;
}

struct Variant {
  std::string name;  // BM_Score_<name>
  std::string kind;
  std::vector<std::pair<std::string, std::string>> options;
  int max_fit_rows;  // fitting cost grows fast for some (exact NTK: N^3)
};

const std::vector<Variant>& Variants() {
  static const std::vector<Variant> v = {
      // evb scores in float32 by default; the F64 variants are its float64 kernels
      {"Evb_Rff256", "evb", {}, 100000},
      {"Evb_Rff256F64", "evb", {{"precision", "float64"}}, 100000},
      {"Evb_Rff1024", "evb", {{"features", "1024"}}, 100000},
      {"Evb_Rff1024F64", "evb", {{"features", "1024"}, {"precision", "float64"}}, 100000},
      {"Evb_Poly2", "evb", {{"basis", "poly2"}}, 100000},
      {"Evb_PaperLinear", "evb", {{"basis", "paper-linear"}}, 100000},
      {"Ij_Trees30", "ij", {{"trees", "30"}}, 64000},
      {"Ij_Trees100", "ij", {}, 64000},
      {"Ij_Trees300", "ij", {{"trees", "300"}}, 16000},
      // ntk scores in float32 by default since 2026-12-24; these keep their names and float64
      {"Ntk_Exact", "ntk", {{"precision", "float64"}}, 4000},
      {"Ntk_Inducing500", "ntk", {{"inducing", "500"}, {"precision", "float64"}}, 64000},
      {"Ntk_ExactF32", "ntk", {}, 4000},
      {"Ntk_Inducing500F32", "ntk", {{"inducing", "500"}}, 64000},
      // kde scores in float32 by default since 2026-12-23; these keep their names and float64
      // (the peers' accuracy: the targets compare them), the F32 variants are the default kernel
      {"Kde_Cv", "kde", {{"precision", "float64"}}, 16000},
      {"Kde_Pca5", "kde", {{"pca", "5"}, {"precision", "float64"}}, 16000},
      {"Kde_Pca5Scott",
       "kde",
       {{"pca", "5"}, {"bandwidth", "scott"}, {"precision", "float64"}},
       16000},  // the sklearn peer's bandwidth
      {"Kde_CvF32", "kde", {}, 16000},
      {"Kde_Pca5ScottF32", "kde", {{"pca", "5"}, {"bandwidth", "scott"}}, 16000},
      {"Kde_Pca5ScottKdTree",
       "kde",
       {{"pca", "5"}, {"bandwidth", "scott"}, {"kde-method", "kdtree"}, {"tol", "1e-8"}},
       16000},
      // red scores in float32 by default since 2026-12-23; Red keeps its name and float64
      {"Red", "red", {{"precision", "float64"}}, 16000},
      {"RedF32", "red", {}, 16000},
  };
  return v;
}

EstimatorOptions OptionsOf(const Variant& v) {
  EstimatorOptions o;
  for (const auto& [k, val] : v.options) o.Set(k, val);
  if (g_smoke && v.kind == "red") o.Set("epochs", "1");
  return o;
}

// fitted once per variant on the expert rows (2000 in smoke mode)
const RewardModel& Fitted(const Variant& v) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<RewardModel>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[v.name];
  if (!slot) {
    const RowMatrix& e = ExpertRows();
    const RowMatrix rows = g_smoke ? RowMatrix(e.topRows(2000)) : e;
    slot = std::make_unique<RewardModel>(FitSupportOnly(rows, kObsDim, v.kind, OptionsOf(v), 1));
  }
  return *slot;
}

int Threads(const benchmark::State& state) {
  return state.range(1) > 0 ? static_cast<int>(state.range(1)) : tbb::info::default_concurrency();
}

void BM_Score(benchmark::State& state, const Variant& v) {
  const RewardModel* fitted = nullptr;
  try {
    fitted = &Fitted(v);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  const RewardModel& model = *fitted;
  const int threads = Threads(state);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
  const RowMatrix q = Resampled(state.range(0), 7);
  Vector omega, reward;
  for (auto _ : state) {
    model.Score(q, &omega, &reward);
    benchmark::DoNotOptimize(omega.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
  state.counters["threads"] = threads;
}

// the EVB rff kernel's main product as a dense GEMM, z = xi A^T with xi (batch x p) and A
// (p x p) full, in 240-row blocks on TBB: the flops of the dense product (the kernel itself skips
// the zero triangle of A, 38% of them at p = 257), without the basis and the norms. Scalar:
// double for the float64 kernels, float for the float32 ones.
template <typename Scalar>
void BM_Gemm_EvbShape(benchmark::State& state) {
  using Rows = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::Index p = state.range(2) + 1;  // rff features + the constant
  const int threads = Threads(state);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
  const Eigen::Index n = state.range(0);
  Rng rng(3);
  Rows xi(n, p);
  for (Eigen::Index i = 0; i < xi.size(); ++i) xi.data()[i] = static_cast<Scalar>(StandardNormal(rng));
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> a(p, p);
  for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = static_cast<Scalar>(StandardNormal(rng));
  Rows z(n, p);
  for (auto _ : state) {
    ForEachBlock(n, kScoreBlockRows, [&](Eigen::Index begin, Eigen::Index len) {
      z.middleRows(begin, len).noalias() = xi.middleRows(begin, len) * a.transpose();
    });
    benchmark::DoNotOptimize(z.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["threads"] = threads;
  state.counters["flops"] = benchmark::Counter(
      2.0 * static_cast<double>(n) * static_cast<double>(p * p) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}

// the machine's multiply-add peak in this build's vector width (64-byte vectors when the build
// has AVX-512, else 32: AVX2): each thread runs 12 independent chains of vector FMAs on registers,
// enough to cover the FMA latency on two ports. A flop is counted 2 per lane per FMA (the GEMM
// convention).
#ifdef __AVX512F__
constexpr int kFmaVectorBytes = 64;
#else
constexpr int kFmaVectorBytes = 32;
#endif
template <typename Scalar>
void BM_Limit_FmaPeak(benchmark::State& state) {
  typedef Scalar V __attribute__((vector_size(kFmaVectorBytes)));
  constexpr int kLanes = kFmaVectorBytes / static_cast<int>(sizeof(Scalar));
  constexpr int kChains = 12;
  const int64_t iters = g_smoke ? 1000 : 1000000;
  const int threads = Threads(state);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
  std::vector<Scalar> sink(static_cast<size_t>(threads));
  for (auto _ : state) {
    tbb::parallel_for(0, threads, [&](int t) {
      V acc[kChains];
      V m, a;
      for (int l = 0; l < kLanes; ++l) {
        m[l] = static_cast<Scalar>(0.9999999);
        a[l] = static_cast<Scalar>(1e-7);
      }
      for (int k = 0; k < kChains; ++k) acc[k] = a * static_cast<Scalar>(k + t);
      for (int64_t i = 0; i < iters; ++i) {
        for (int k = 0; k < kChains; ++k) acc[k] = acc[k] * m + a;
      }
      V total = acc[0];
      for (int k = 1; k < kChains; ++k) total += acc[k];
      sink[static_cast<size_t>(t)] = total[0];
    });
    benchmark::DoNotOptimize(sink.data());
    benchmark::ClobberMemory();
  }
  // items are flops here, so items_per_second is the flop rate bench/report.py reads
  state.SetItemsProcessed(state.iterations() * 2 * kLanes * kChains * iters * threads);
  state.counters["threads"] = threads;
}

// the machine's memory bandwidth: a sum over a 256 MB array (bytes/s; for the brute-force bounds
// of KDE and the forest in bench/report.py)
void BM_Limit_MemoryRead(benchmark::State& state) {
  const int threads = Threads(state);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
  const Eigen::Index n = g_smoke ? (1 << 16) : (Eigen::Index{1} << 25);  // doubles
  Vector a = Vector::LinSpaced(n, 0.0, 1.0);
  constexpr Eigen::Index kChunk = 1 << 16;
  std::vector<double> partial(static_cast<size_t>((n + kChunk - 1) / kChunk));
  for (auto _ : state) {
    ForEachBlock(n, kChunk, [&](Eigen::Index begin, Eigen::Index len) {
      partial[static_cast<size_t>(begin / kChunk)] = a.segment(begin, len).sum();
    });
    benchmark::DoNotOptimize(partial.data());
    benchmark::ClobberMemory();
  }
  state.SetBytesProcessed(state.iterations() * n * static_cast<int64_t>(sizeof(double)));
  state.counters["threads"] = threads;
}

void BM_Fit(benchmark::State& state, const Variant& v) {
  const RowMatrix rows = Resampled(state.range(0), 11);
  for (auto _ : state) {
    try {
      RewardModel m = FitSupportOnly(rows, kObsDim, v.kind, OptionsOf(v), 1);
      benchmark::DoNotOptimize(&m);
    } catch (const std::exception& e) {
      state.SkipWithError(e.what());
      break;
    }
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

void Register() {
  const std::vector<int64_t> batches =
      g_smoke ? std::vector<int64_t>{16} : std::vector<int64_t>{1, 16, 256, 4096, 65536};
  const std::vector<int64_t> threads =
      g_smoke ? std::vector<int64_t>{1} : std::vector<int64_t>{1, 0};  // 0: all
  for (const Variant& v : Variants()) {
    auto* b = benchmark::RegisterBenchmark(("BM_Score_" + v.name).c_str(), BM_Score, v);
    for (int64_t n : batches)
      for (int64_t t : threads) b->Args({n, t});
    b->ArgNames({"rows", "threads"})->UseRealTime()->Unit(benchmark::kMicrosecond);
  }
  for (int64_t features : {256, 1024}) {
    // BM_Gemm_EvbShape<features> in double, BM_Gemm_EvbShapeF32_<features> in float
    for (const bool f32 : {false, true}) {
      std::string name = f32 ? "BM_Gemm_EvbShapeF32_" : "BM_Gemm_EvbShape";
      name.append(std::to_string(features));
      auto* b = benchmark::RegisterBenchmark(name.c_str(), f32 ? BM_Gemm_EvbShape<float> : BM_Gemm_EvbShape<double>);
      for (int64_t n : batches)
        for (int64_t t : threads) b->Args({n, t, features});
      b->ArgNames({"rows", "threads", "features"})->UseRealTime()->Unit(benchmark::kMicrosecond);
    }
  }
  for (const bool f32 : {false, true}) {
    auto* b = benchmark::RegisterBenchmark(f32 ? "BM_Limit_FmaPeakF32" : "BM_Limit_FmaPeakF64",
                                           f32 ? BM_Limit_FmaPeak<float> : BM_Limit_FmaPeak<double>);
    for (int64_t t : threads) b->Args({0, t});
    b->ArgNames({"rows", "threads"})->UseRealTime()->Unit(benchmark::kMillisecond);
  }
  {
    auto* b = benchmark::RegisterBenchmark("BM_Limit_MemoryRead", BM_Limit_MemoryRead);
    for (int64_t t : threads) b->Args({0, t});
    b->ArgNames({"rows", "threads"})->UseRealTime()->Unit(benchmark::kMillisecond);
  }
  for (const Variant& v : Variants()) {
    auto* b = benchmark::RegisterBenchmark(("BM_Fit_" + v.name).c_str(), BM_Fit, v);
    for (int64_t n : {1000, 4000, 16000, 64000, 100000})
      if (n <= v.max_fit_rows && !g_smoke) b->Arg(n);
    if (g_smoke) b->Arg(2000);
    b->ArgNames({"rows"})->UseRealTime()->Unit(benchmark::kMillisecond)->Iterations(g_smoke ? 1 : 3);
  }
}

}  // namespace
}  // namespace evb

int main(int argc, char** argv) {
  // --smoke is ours; everything else goes to Google Benchmark
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--smoke") == 0)
      evb::g_smoke = true;
    else
      args.push_back(argv[i]);
  }
  int n = static_cast<int>(args.size());
  evb::Register();
  benchmark::AddCustomContext("evb_build_type", EVB_BUILD_TYPE);  // ours, not the library's
  benchmark::AddCustomContext("evb_smoke", evb::g_smoke ? "1" : "0");
  benchmark::Initialize(&n, args.data());
  if (benchmark::ReportUnrecognizedArguments(n, args.data())) return 2;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
