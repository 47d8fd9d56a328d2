// The spring-network kernels, on the cloth, on two threads give bitwise the results of one
// thread (every particle sums its springs in increasing spring order), with anchors and
// contact too.
#include <gtest/gtest.h>

#include <set>

#include "odestudy/integrators/linearized_implicit.hpp"
#include "odestudy/problems/cloth/cloth.hpp"
#include "odestudy/problems/network/parallel.hpp"

namespace odestudy {
namespace {

// n = 64 has 23938 springs, above the kernels' serial threshold.
struct Scene {
  Cloth cloth;
  Vec x, v, p;
  explicit Scene(const std::string& extra) : cloth(parameters(extra)) {
    const Eigen::Index n = cloth.dofs();
    x = cloth.rest_positions();
    v.resize(n);
    p.resize(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      x[k] += 0.05 * cloth.spacing() * std::sin(1.3 * static_cast<double>(k));
      v[k] = std::cos(0.7 * static_cast<double>(k));
      p[k] = std::sin(0.11 * static_cast<double>(k));
    }
  }
  static Parameters parameters(const std::string& extra) {
    Parameters q(cloth_parameters());
    q.set("n", "64");
    if (!extra.empty()) {
      const auto [name, value] = split_assignment(extra);
      q.set(name, value);
    }
    return q;
  }
};

struct Outputs {
  Vec f, kp, Ap;
  SpMat K, D;
};

Outputs evaluate(const Scene& s, int threads) {
  set_kernel_threads(threads);
  Outputs o;
  o.f.resize(s.cloth.dofs());
  o.kp.resize(s.cloth.dofs());
  o.Ap.resize(s.cloth.dofs());
  s.cloth.force(0.0, s.x, s.v, o.f);
  s.cloth.force_jacobians(0.0, s.x, s.v, &o.K, &o.D, Stiffness::exact);
  s.cloth.apply_stiffness(0.0, s.x, s.v, Stiffness::spring_definite, s.p, o.kp);
  symmetric_product(o.D, s.p, o.Ap);
  set_kernel_threads(1);
  return o;
}

bool identical(const Vec& a, const Vec& b) {
  return a.size() == b.size() && std::equal(a.data(), a.data() + a.size(), b.data());
}

TEST(ClothParallel, TwoThreadsGiveBitwiseTheSerialResults) {
  for (const std::string extra : {"", "anchor_ks=10", "obstacle=sphere"}) {
    SCOPED_TRACE(extra);
    const Scene s(extra);
    const Outputs serial = evaluate(s, 1);
    const Outputs parallel = evaluate(s, 2);
    EXPECT_TRUE(identical(serial.f, parallel.f));
    EXPECT_TRUE(identical(serial.kp, parallel.kp));
    EXPECT_TRUE(identical(serial.Ap, parallel.Ap));
    EXPECT_TRUE(identical(Eigen::Map<const Vec>(serial.K.valuePtr(), serial.K.nonZeros()),
                          Eigen::Map<const Vec>(parallel.K.valuePtr(), parallel.K.nonZeros())));
    EXPECT_TRUE(identical(Eigen::Map<const Vec>(serial.D.valuePtr(), serial.D.nonZeros()),
                          Eigen::Map<const Vec>(parallel.D.valuePtr(), parallel.D.nonZeros())));
  }
}

// CG's fused vector passes sum fixed blocks in a fixed order: a solve long enough to run them
// in parallel (n above their serial threshold) gives bitwise the serial iterate, and solves.
TEST(ClothParallel, ConjugateGradientsOnTwoThreadsGiveBitwiseTheSerialSolve) {
  const Eigen::Index n = 100'000;
  std::vector<Eigen::Triplet<double>> entries;
  for (Eigen::Index i = 0; i < n; ++i) {
    entries.emplace_back(i, i,
                         4.0 + std::sin(0.3 * static_cast<double>(i)));  // SPD: diagonally dominant
    if (i + 1 < n) {
      entries.emplace_back(i, i + 1, -1.0);
      entries.emplace_back(i + 1, i, -1.0);
    }
  }
  SpMat A(n, n);
  A.setFromTriplets(entries.begin(), entries.end());
  Vec b(n);
  for (Eigen::Index i = 0; i < n; ++i) b[i] = std::cos(0.01 * static_cast<double>(i));
  const Vec inverse_diagonal = A.diagonal().cwiseInverse();
  auto solve = [&](int threads, Vec& x) {
    set_kernel_threads(threads);
    CgWorkspace w;
    w.resize(n);
    x.resize(n);
    const CgResult r = preconditioned_cg([&](CRef q, VRef out) { symmetric_product(A, q, out); },
                                         inverse_diagonal, b, x, 1e-10, 1000, w);
    set_kernel_threads(1);
    return r;
  };
  Vec serial, parallel;
  const CgResult one = solve(1, serial);
  const CgResult two = solve(2, parallel);
  ASSERT_EQ(one.outcome, CgResult::Outcome::converged);
  EXPECT_EQ(one.iterations, two.iterations);
  EXPECT_TRUE(identical(serial, parallel));
  // The recursive residual's bound holds for the true one too, up to round-off growth.
  EXPECT_LT((b - A * serial).norm(), 1e-9 * b.norm());
}

TEST(ClothParallel, ThreadCountIsOptInAndClamped) {
  EXPECT_EQ(kernel_threads(), 1);
  set_kernel_threads(0);
  EXPECT_EQ(kernel_threads(), 1);
  set_kernel_threads(1);
}

}  // namespace
}  // namespace odestudy
