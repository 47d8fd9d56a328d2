// The spring network's inner kernels on the cloth at n = 16 .. 256 on 1 and 2 threads: the force
// (springs and dampers), the stiffness assembly (values refilled in the fixed pattern), the
// products with A = M - h^2 K assembled and matrix-free, and CG iterations with the assembled A.
// Each reports springs/s, ns per spring, the bytes, flops, square roots and divisions per spring
// counted from the code (see the cost functions below), and time / floor, where the floor
// comes from this binary's own triad and arithmetic measurements (bench_support.hpp).
//
// vs_plain/<kernel>/n:N runs a kernel and its plain reference (problems/network/
// plain_kernels.hpp: the textbook scalar loop over the spring list in mesh order, compiled into
// this binary) alternately on one thread, timing every call, and reports the medians in ns per
// spring and their ratio ours / plain (the target: <= 0.6 at n = 128). Like every other
// benchmark here it runs the version of the spring kernels in use (spring_kernels.hpp: AVX2
// where the processor has it, unless ODESTUDY_KERNELS=baseline); vs_plain/<kernel>/baseline/n:N
// runs the baseline (SSE2) version in the same way, where the two differ.
#include "bench/bench_support.hpp"
#include "odestudy/integrators/linearized_implicit.hpp"
#include "odestudy/problems/network/plain_kernels.hpp"
#include "odestudy/problems/network/spring_kernels.hpp"

namespace odestudy::bench {

namespace {

// The implicit step size of the products (the system matrix of implicit-euler-cg).
constexpr double kH = 1e-3;
constexpr long kCgIterations = 10;

struct Scene {
  std::unique_ptr<Cloth> cloth;
  Vec y, f;
  double springs = 0.0, particles = 0.0, dofs = 0.0;

  explicit Scene(int n) : cloth(make_cloth(n)), y(stirred_state(*cloth)), f(cloth->dofs()) {
    springs = static_cast<double>(cloth->springs().size());
    particles = static_cast<double>(n) * n;
    dofs = 3.0 * particles;
  }
  auto x() const { return y.head(cloth->dofs()); }
  auto v() const { return y.tail(cloth->dofs()); }
};

// SpringNetwork::eval_force: per spring its 32-byte record; per particle x and v read once, f
// written once (24 B each). Per spring d = xj - xi (3), L = |d| (5, 1 sqrt), 1 / L (1
// division), r = d (1 / L) (3), u = vj - vi (3), u.r (5), k (L - l0) + kd u.r (4), (...) r (3),
// f_i += and f_j -= (6): 32 flops.
KernelCost force_cost(const Scene& s) {
  return {32.0 * s.springs + 72.0 * s.particles, 32.0 * s.springs, s.springs, s.springs};
}

// A spring's geometry (spring_lanes.inc): d (3), L (5, 1 sqrt), 1 / L (1 division), r (3): 14
// flops; its K_ij = a I + b r r^T: t = 1 - l0 / L (2), a, b (3), r r^T (9), b (...) (9), + a on
// the diagonal (3): 26 flops.
constexpr double kGeometryFlops = 14.0;
constexpr double kBlockFlops = 26.0;

// SpringNetwork::eval_force_jacobians of K alone into a K that holds the pattern: the pattern
// check compares K's column starts with the pattern's (2 x 4 (3N + 1)) and reads K's row
// indices as it writes the values (4 nnz, BlockPattern::begin_refill); per spring its record in
// block order (32 B), its place in it (4 B), its endpoints (8 B), its two incidences (8 B), its
// two entries of the columns' row order (16 B) and its two off-diagonal blocks written (2 x 72
// B; the ring of computed blocks stays in the cache); per particle x (24 B), its incidences'
// and column entries' starts (16 B), its diagonal entry of the row order (8 B) and its
// diagonal block written (72 B). Each spring's block is computed once: the geometry, the block
// and its two subtractions from the diagonal blocks (2 x 9 flops), 1 square root and 1
// division a spring.
KernelCost assembly_cost(const Scene& s, double nnz) {
  const double index_bytes = 4.0 * nnz + 2.0 * 4.0 * (s.dofs + 1.0);
  return {index_bytes + 212.0 * s.springs + 120.0 * s.particles,
          (kGeometryFlops + kBlockFlops + 18.0) * s.springs, s.springs, s.springs};
}

// A q through symmetric_product: values and row indices (12 B per nonzero), column starts
// (4 B per column), q read and out written (16 B per DOF); 2 flops per nonzero.
KernelCost assembled_product_cost(const Scene& s, double nnz) {
  return {12.0 * nnz + 4.0 * (s.dofs + 1.0) + 16.0 * s.dofs, 2.0 * nnz, 0.0, 0.0};
}

// SpringNetwork::apply_stiffness then out = m q - h^2 K q: per spring its record, the geometry,
// t, a, b (5), q = p_j - p_i (3), B q = a q + b (r.q) r (15) and the two updates (6); per
// particle x, p read and K p written (72 B), then m, q, K p read and out written (96 B), 3
// flops per DOF.
KernelCost matrix_free_product_cost(const Scene& s) {
  return {32.0 * s.springs + 168.0 * s.particles,
          (kGeometryFlops + 29.0) * s.springs + 3.0 * s.dofs, s.springs, s.springs};
}

// preconditioned_cg for kCgIterations iterations: per iteration one product and the vector
// passes as written (p.Ap 2, x += 2 + 1, r -= 2 + 1, |r|^2 1, z = P r 2 + 1, r.z 2, p = z + b p
// 2 + 1: 19 vectors of 8 B per DOF, 15 flops per DOF); once per solve x = 0, |b|^2, r = b,
// z = P r, p = z, r.z (12 vectors).
KernelCost cg_cost(const Scene& s, double nnz) {
  const KernelCost product = assembled_product_cost(s, nnz);
  const double iterations = static_cast<double>(kCgIterations);
  return {iterations * (product.bytes + 19.0 * 8.0 * s.dofs) + 12.0 * 8.0 * s.dofs,
          iterations * (product.flops + 15.0 * s.dofs) + 4.0 * s.dofs, 0.0, 0.0};
}

// A = M - h^2 K with K the notes' definite stiffness at the scene's state (every DOF given
// the particle mass, so A is SPD; the pins do not change the cost).
SpMat system_matrix(const Scene& s) {
  SpMat K;
  s.cloth->force_jacobians(0.0, s.x(), s.v(), &K, nullptr, Stiffness::spring_definite);
  SpMat A = -kH * kH * K;
  for (Eigen::Index i = 0; i < A.rows(); ++i) A.coeffRef(i, i) += s.cloth->particle_mass();
  A.makeCompressed();
  return A;
}

// Runs `call` in the timed loop on the requested threads and reports it against `cost`.
template <class Call>
void run_kernel(benchmark::State& state, const Scene& s, const KernelCost& cost, const Call& call) {
  const int threads = set_threads(static_cast<int>(state.range(1)));
  call();  // warm-up
  Stopwatch w;
  w.start();
  for (auto _ : state) {
    call();
    benchmark::ClobberMemory();
  }
  report_kernel(state, cost, s.springs, threads, w.seconds());
  set_threads(1);
}

void force(benchmark::State& state) {
  Scene s(static_cast<int>(state.range(0)));
  run_kernel(state, s, force_cost(s), [&] { s.cloth->force(0.0, s.x(), s.v(), s.f); });
}

void assembly(benchmark::State& state) {
  Scene s(static_cast<int>(state.range(0)));
  SpMat K;
  s.cloth->force_jacobians(0.0, s.x(), s.v(), &K, nullptr, Stiffness::spring_definite);
  run_kernel(state, s, assembly_cost(s, static_cast<double>(K.nonZeros())), [&] {
    s.cloth->force_jacobians(0.0, s.x(), s.v(), &K, nullptr, Stiffness::spring_definite);
  });
}

void product_assembled(benchmark::State& state) {
  Scene s(static_cast<int>(state.range(0)));
  const SpMat A = system_matrix(s);
  const Vec q = s.v();
  run_kernel(state, s, assembled_product_cost(s, static_cast<double>(A.nonZeros())),
             [&] { symmetric_product(A, q, s.f); });
}

void product_matrix_free(benchmark::State& state) {
  Scene s(static_cast<int>(state.range(0)));
  const Vec q = s.v();
  const Vec mass = Vec::Constant(s.cloth->dofs(), s.cloth->particle_mass());
  Vec kq(s.cloth->dofs());
  run_kernel(state, s, matrix_free_product_cost(s), [&] {
    s.cloth->apply_stiffness(0.0, s.x(), s.v(), Stiffness::spring_definite, q, kq);
    s.f = mass.cwiseProduct(q) - kH * kH * kq;  // (M - h^2 K) q
  });
}

void cg_iterations(benchmark::State& state) {
  Scene s(static_cast<int>(state.range(0)));
  const SpMat A = system_matrix(s);
  const Vec inverse_diagonal = A.diagonal().cwiseInverse();
  const Vec b = s.v();
  CgWorkspace w;
  w.resize(s.cloth->dofs());
  // Tolerance 0: exactly kCgIterations iterations every call.
  run_kernel(state, s, cg_cost(s, static_cast<double>(A.nonZeros())), [&] {
    preconditioned_cg([&](CRef q, VRef out) { symmetric_product(A, q, out); }, inverse_diagonal, b,
                      s.f, 0.0, kCgIterations, w);
  });
  state.counters["cg_iterations_per_call"] = kCgIterations;
}

// Times ours() and plain() alternately on one thread and reports both medians per spring and
// their ratio.
template <class Ours, class Plain>
void side_by_side(benchmark::State& state, bool baseline, const Scene& s, const Ours& ours,
                  const Plain& plain) {
  set_threads(1);
  const KernelIsa chosen = kernel_isa();
  if (baseline) set_kernel_isa(KernelIsa::baseline);
  const Medians m = alternate(state, ours, plain);
  set_kernel_isa(chosen);
  state.counters["ours_ns_per_spring"] = 1e9 * m.a / s.springs;
  state.counters["plain_ns_per_spring"] = 1e9 * m.b / s.springs;
  state.counters["ours_over_plain"] = m.a / m.b;
  state.counters["springs"] = s.springs;
}

void force_vs_plain(benchmark::State& state, bool baseline) {
  Scene s(static_cast<int>(state.range(0)));
  const Cloth& c = *s.cloth;
  Vec f_plain(c.dofs());
  side_by_side(
      state, baseline, s, [&] { c.force(0.0, s.x(), s.v(), s.f); },
      [&] { plain::force(c.springs(), c.masses(), c.gravity(), s.x(), s.v(), f_plain); });
}

// K of the definite kind and D (what baraff-witkin and implicit-euler-cg assemble), refilled
// in the pattern.
void assembly_vs_plain(benchmark::State& state, bool baseline) {
  Scene s(static_cast<int>(state.range(0)));
  const Cloth& c = *s.cloth;
  const BlockPattern pattern = plain::pattern_of(c);
  SpMat K, D, K_plain = pattern.pattern(), D_plain = pattern.pattern();
  side_by_side(
      state, baseline, s,
      [&] { c.force_jacobians(0.0, s.x(), s.v(), &K, &D, Stiffness::spring_definite); },
      [&] {
        plain::assemble(c.springs(), pattern, s.x(), s.v(), Stiffness::spring_definite, &K_plain,
                        &D_plain);
      });
}

// K p of the definite kind (what the matrix-free CG applies).
void product_matrix_free_vs_plain(benchmark::State& state, bool baseline) {
  Scene s(static_cast<int>(state.range(0)));
  const Cloth& c = *s.cloth;
  const Vec q = s.v();
  Vec kq_plain(c.dofs());
  side_by_side(
      state, baseline, s,
      [&] { c.apply_stiffness(0.0, s.x(), s.v(), Stiffness::spring_definite, q, s.f); },
      [&] {
        plain::apply_stiffness(c.springs(), s.x(), s.v(), Stiffness::spring_definite, q, kq_plain);
      });
}

void plain_sizes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"n"});
  for (int n : {16, 32, 64, 128}) b->Args({n});
  b->UseRealTime()->Unit(benchmark::kMicrosecond);
}

void sizes_and_threads(benchmark::internal::Benchmark* b) {
  b->ArgNames({"n", "threads"});
  for (int n : kSizes)
    for (int t = 1; t <= std::min(2, max_threads()); ++t) b->Args({n, t});
  b->UseRealTime()->Unit(benchmark::kMicrosecond);
}

BENCHMARK(force)->Apply(sizes_and_threads);
BENCHMARK(assembly)->Apply(sizes_and_threads);
BENCHMARK(product_assembled)->Apply(sizes_and_threads);
BENCHMARK(product_matrix_free)->Apply(sizes_and_threads);
BENCHMARK(cg_iterations)->Apply(sizes_and_threads);
BENCHMARK_CAPTURE(force_vs_plain, in_use, false)->Name("vs_plain/force")->Apply(plain_sizes);
BENCHMARK_CAPTURE(assembly_vs_plain, in_use, false)->Name("vs_plain/assembly")->Apply(plain_sizes);
BENCHMARK_CAPTURE(product_matrix_free_vs_plain, in_use, false)
    ->Name("vs_plain/product_matrix_free")
    ->Apply(plain_sizes);
// The baseline beside the version in use, where they differ.
[[maybe_unused]] const bool kBaselineRegistered = [] {
  if (kernel_isa() == KernelIsa::baseline) return false;
  using Kernel = void (*)(benchmark::State&, bool);
  const std::pair<const char*, Kernel> kernels[] = {
      {"vs_plain/force/baseline", force_vs_plain},
      {"vs_plain/assembly/baseline", assembly_vs_plain},
      {"vs_plain/product_matrix_free/baseline", product_matrix_free_vs_plain}};
  for (const auto& [name, kernel] : kernels)
    benchmark::RegisterBenchmark(name, kernel, true)->Apply(plain_sizes);
  return true;
}();

}  // namespace

}  // namespace odestudy::bench

int main(int argc, char** argv) {
  return odestudy::bench::run_benchmarks(argc, argv);
}
