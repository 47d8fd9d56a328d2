#include "bench/bench_support.hpp"

#include "odestudy/integrators/sundials/arkode.hpp"
#include "odestudy/integrators/sundials/cvode.hpp"
#include "odestudy/problems/network/parallel.hpp"
#include "odestudy/problems/network/spring_kernels.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

#include <time.h>

#include <algorithm>
#include <cmath>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace odestudy::bench {

std::unique_ptr<Cloth> make_cloth(int n, const std::vector<std::string>& settings) {
  Parameters p(cloth_parameters());
  p.set("n", std::to_string(n));
  for (const std::string& s : settings) {
    const auto [name, value] = split_assignment(s);
    p.set(name, value);
  }
  return std::make_unique<Cloth>(p);
}

Vec stirred_state(const Cloth& cloth) {
  Vec y = cloth.initial_state();
  const Eigen::Index dofs = cloth.dofs();
  const double s = cloth.spacing();
  // Offsets of a tenth of the spacing, velocities of about 1 m/s, neither periodic in the grid.
  for (Eigen::Index k = 0; k < dofs; ++k) {
    const double phase = static_cast<double>(k);
    y[k] += 0.1 * s * std::sin(1.7 * phase);
    y[dofs + k] = std::cos(0.37 * phase);
  }
  return y;
}

int set_threads(int threads) {
#ifdef _OPENMP
  omp_set_num_threads(threads);
#endif
  set_kernel_threads(threads);
  return kernel_threads();
}

int max_threads() {
#ifdef _OPENMP
  return omp_get_num_procs();
#else
  return 1;
#endif
}

namespace {

template <class F>
double median_seconds(const F& run, int repetitions) {
  std::vector<double> t;
  for (int r = 0; r < repetitions; ++r) {
    Stopwatch w;
    w.start();
    run();
    t.push_back(w.seconds());
  }
  std::nth_element(t.begin(), t.begin() + repetitions / 2, t.end());
  return t[static_cast<std::size_t>(repetitions / 2)];
}

// a = b + s c over arrays far larger than the caches (3 x 64 MB): 24 bytes an element.
double triad_bandwidth(int threads) {
  const std::ptrdiff_t n = std::ptrdiff_t{1} << 23;
  std::vector<double> a(static_cast<std::size_t>(n), 0.0), b(a.size(), 1.0), c(a.size(), 2.0);
  const double s = 3.0;
  set_threads(threads);
  const auto triad = [&] {
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t i = 0; i < n; ++i)
      a[static_cast<std::size_t>(i)] =
          b[static_cast<std::size_t>(i)] + s * c[static_cast<std::size_t>(i)];
    benchmark::DoNotOptimize(a.data());
    benchmark::ClobberMemory();
  };
  triad();  // first touch
  const double t = median_seconds(triad, 7);
  return 24.0 * static_cast<double>(n) / t;
}

// SSE2 registers for arithmetic.inc (two doubles; every x86-64 processor has them), or two
// doubles of the compiler's generic vectors elsewhere.
#if defined(__SSE2__)
using Lanes = __m128d;
Lanes load(const double* a) {
  return _mm_load_pd(a);
}
void store(double* a, Lanes v) {
  _mm_store_pd(a, v);
}
Lanes splat(double c) {
  return _mm_set1_pd(c);
}
Lanes lane_sqrt(Lanes a) {
  return _mm_sqrt_pd(a);
}
#else
using Lanes = double __attribute__((vector_size(16)));
Lanes load(const double* a) {
  return Lanes{a[0], a[1]};
}
void store(double* a, Lanes v) {
  a[0] = v[0], a[1] = v[1];
}
Lanes splat(double c) {
  return Lanes{c, c};
}
Lanes lane_sqrt(Lanes a) {
  return Lanes{std::sqrt(a[0]), std::sqrt(a[1])};
}
#endif
constexpr int kLanes = 2;

#include "bench/arithmetic.inc"

Machine measure_machine() {
  Machine m;
  m.bandwidth[1] = triad_bandwidth(1);
  m.bandwidth[2] = max_threads() >= 2 ? triad_bandwidth(2) : m.bandwidth[1];
  set_threads(1);
  m.baseline = measure_arithmetic();
  const KernelIsa chosen = kernel_isa();
  if (set_kernel_isa(KernelIsa::avx2)) m.has_avx2 = avx2_arithmetic(m.avx2);
  set_kernel_isa(chosen);
  return m;
}

}  // namespace

Arithmetic baseline_arithmetic() {
  return measure_arithmetic();
}

const Machine& machine() {
  static const Machine m = measure_machine();
  return m;
}

double floor_seconds(const KernelCost& cost, int threads) {
  const Machine& m = machine();
  const int t = std::clamp(threads, 1, 2);
  const double memory = cost.bytes / m.bandwidth[t];
  // The throughputs of the registers the spring kernels run on.
  const Arithmetic& a = m.has_avx2 && kernel_isa() == KernelIsa::avx2 ? m.avx2 : m.baseline;
  const double arithmetic =
      std::max(cost.flops / a.flops, cost.sqrts / a.sqrts + cost.divides / a.divides) / t;
  return std::max(memory, arithmetic);
}

void report_kernel(benchmark::State& state, const KernelCost& cost, double springs, int threads,
                   double seconds) {
  using benchmark::Counter;
  const double calls = static_cast<double>(state.iterations());
  state.SetItemsProcessed(static_cast<std::int64_t>(calls * springs));
  state.counters["springs"] = springs;
  state.counters["threads"] = threads;
  state.counters["ns_per_spring"] = 1e9 * seconds / (calls * springs);
  state.counters["bytes_per_spring"] = cost.bytes / springs;
  state.counters["flops_per_spring"] = cost.flops / springs;
  state.counters["sqrt_div_per_spring"] = (cost.sqrts + cost.divides) / springs;
  const double floor = floor_seconds(cost, threads);
  state.counters["floor_ns"] = 1e9 * floor;
  state.counters["time_over_floor"] = seconds / calls / floor;
}

long adaptive_internal_steps(const Integrator& integrator) {
  if (const auto* c = dynamic_cast<const CvodeIntegrator*>(&integrator))
    return c->solver_counters().steps;
  if (const auto* a = dynamic_cast<const ArkodeIntegrator*>(&integrator))
    return a->solver_counters().steps;
  return 0;
}

int run_benchmarks(int argc, char** argv) {
  use_passive_waiting(argv);  // as the command line does (parallel.hpp)
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  const Machine& m = machine();
  const char* policy = std::getenv("OMP_WAIT_POLICY");
  benchmark::AddCustomContext("omp_wait_policy", policy != nullptr ? policy : "unset");
  benchmark::AddCustomContext("triad_bytes_per_s_1thread", std::to_string(m.bandwidth[1]));
  benchmark::AddCustomContext("triad_bytes_per_s_2threads", std::to_string(m.bandwidth[2]));
  benchmark::AddCustomContext("multiply_add_flops_per_s", std::to_string(m.baseline.flops));
  benchmark::AddCustomContext("sqrt_per_s", std::to_string(m.baseline.sqrts));
  benchmark::AddCustomContext("divide_per_s", std::to_string(m.baseline.divides));
  if (m.has_avx2) {
    benchmark::AddCustomContext("avx2_multiply_add_flops_per_s", std::to_string(m.avx2.flops));
    benchmark::AddCustomContext("avx2_sqrt_per_s", std::to_string(m.avx2.sqrts));
    benchmark::AddCustomContext("avx2_divide_per_s", std::to_string(m.avx2.divides));
  }
  benchmark::AddCustomContext("spring_kernels", std::string(kernel_isa_name(kernel_isa())));
  benchmark::AddCustomContext("omp_procs", std::to_string(max_threads()));
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

}  // namespace odestudy::bench
