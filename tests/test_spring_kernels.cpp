// The spring kernels' versions (problems/network/spring_kernels.hpp) give bitwise the same
// force, K and D for every stiffness kind, and K p, on a stirred cloth, a stirred soft body and
// a cloth whose dampers are off on every third spring (so that the damper terms' lanes differ
// within a register); on one thread and, for the cloth at n = 64 (above the kernels' serial
// threshold), on two threads against the baseline on one. Skipped where the processor has no
// AVX2 (then only the baseline exists). And the assembly's refill does not misfill a matrix
// whose pattern differs from the network's only in its row indices, and a refill of a matrix
// that holds the pattern overwrites every value with the bits of a fresh assembly.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <numbers>

#include "odestudy/problems/cloth/cloth.hpp"
#include "odestudy/problems/network/spring_kernels.hpp"
#include "odestudy/problems/softbody/softbody.hpp"

namespace odestudy {
namespace {

constexpr Stiffness kKinds[] = {Stiffness::exact, Stiffness::spring, Stiffness::spring_definite};

Parameters cloth_with(int n) {
  Parameters q(cloth_parameters());
  q.set("n", std::to_string(n));
  return q;
}

// The cloth's springs with the damper of every third one removed.
std::unique_ptr<SpringNetwork> partly_damped_cloth() {
  const Parameters q = cloth_with(24);
  NetworkDescription d = cloth_description(q);
  for (std::size_t s = 0; s < d.springs.size(); s += 3) d.springs[s].spring.kd = 0.0;
  return std::make_unique<SpringNetwork>(q, std::move(d));
}

// The cloth of side n with its particles renumbered p -> 1237 p mod n^2 (1237 is odd, n a power
// of 2: a bijection), so that a particle's neighbours are far apart in the numbering and the
// assembly's blocks are not computed in mesh order (its ring then holds all of them).
std::unique_ptr<SpringNetwork> renumbered_cloth(int n) {
  const Parameters q = cloth_with(n);
  NetworkDescription d = cloth_description(q);
  const Eigen::Index count = d.masses.size();
  const auto to = [&](Eigen::Index p) { return 1237 * p % count; };
  const auto permute = [&](Vec& a) {
    if (a.size() == 0) return;
    Vec b(a.size());
    for (Eigen::Index p = 0; p < count; ++p) b.segment<3>(3 * to(p)) = a.segment<3>(3 * p);
    a = b;
  };
  permute(d.rest_positions);
  permute(d.initial_positions);
  permute(d.initial_velocities);
  for (NetworkSpring& s : d.springs) s.i = to(s.i), s.j = to(s.j);
  for (DistanceLink& l : d.links) l.i = to(l.i), l.j = to(l.j);
  for (Eigen::Index& p : d.pinned) p = to(p);
  std::sort(d.pinned.begin(), d.pinned.end());
  return std::make_unique<SpringNetwork>(q, std::move(d));
}

// A state with stretched and compressed springs (both signs of the transverse factor), moving.
struct State {
  Vec x, v, p;
  explicit State(const SpringNetwork& net) {
    double shortest = INFINITY;
    for (const NetworkSpring& s : net.springs()) shortest = std::min(shortest, s.spring.l0);
    const Eigen::Index dofs = net.dofs();
    x = net.rest_positions();
    v.resize(dofs);
    p.resize(dofs);
    for (Eigen::Index k = 0; k < dofs; ++k) {
      x[k] += 0.2 * shortest * std::sin(1.3 * static_cast<double>(k));
      v[k] = std::cos(0.7 * static_cast<double>(k));
      p[k] = std::sin(0.11 * static_cast<double>(k));
    }
  }
};

struct Outputs {
  Vec f;
  std::vector<Vec> Kp;
  std::vector<SpMat> K, D;
};

Outputs evaluate(const SpringNetwork& net, const State& s, KernelIsa isa, int threads) {
  EXPECT_TRUE(set_kernel_isa(isa));
  EXPECT_EQ(kernel_isa(), isa);
  const ScopedKernelThreads scope(threads);
  Outputs o;
  o.f.resize(net.dofs());
  net.force(0.0, s.x, s.v, o.f);
  for (Stiffness kind : kKinds) {
    o.Kp.emplace_back(net.dofs());
    net.apply_stiffness(0.0, s.x, s.v, kind, s.p, o.Kp.back());
    o.K.emplace_back();
    o.D.emplace_back();
    net.force_jacobians(0.0, s.x, s.v, &o.K.back(), &o.D.back(), kind);
  }
  return o;
}

// Bitwise equal (NaN and signed zeros included), and not all zero.
void expect_same_bits(const double* a, const double* b, Eigen::Index size, const char* what) {
  ASSERT_GT(size, 0) << what;
  EXPECT_EQ(std::memcmp(a, b, sizeof(double) * static_cast<std::size_t>(size)), 0) << what;
  double largest = 0.0;
  for (Eigen::Index k = 0; k < size; ++k) largest = std::max(largest, std::abs(a[k]));
  EXPECT_GT(largest, 0.0) << what;
}

void expect_same(const Outputs& a, const Outputs& b) {
  expect_same_bits(a.f.data(), b.f.data(), a.f.size(), "force");
  for (std::size_t k = 0; k < std::size(kKinds); ++k) {
    SCOPED_TRACE(static_cast<int>(kKinds[k]));
    expect_same_bits(a.Kp[k].data(), b.Kp[k].data(), a.Kp[k].size(), "K p");
    ASSERT_EQ(a.K[k].nonZeros(), b.K[k].nonZeros());
    ASSERT_EQ(a.D[k].nonZeros(), b.D[k].nonZeros());
    expect_same_bits(a.K[k].valuePtr(), b.K[k].valuePtr(), a.K[k].nonZeros(), "K");
    expect_same_bits(a.D[k].valuePtr(), b.D[k].valuePtr(), a.D[k].nonZeros(), "D");
  }
}

// Compares the versions on `net`, restoring the chosen one.
void compare_versions(const SpringNetwork& net, int avx2_threads) {
  const KernelIsa chosen = kernel_isa();
  if (!set_kernel_isa(KernelIsa::avx2)) GTEST_SKIP() << "the processor has no AVX2";
  const State s(net);
  const Outputs baseline = evaluate(net, s, KernelIsa::baseline, 1);
  const Outputs avx2 = evaluate(net, s, KernelIsa::avx2, avx2_threads);
  expect_same(baseline, avx2);
  set_kernel_isa(chosen);
}

TEST(SpringKernels, Avx2GivesTheBaselineBitsOnACloth) {
  compare_versions(Cloth(cloth_with(24)), 1);
}

TEST(SpringKernels, Avx2GivesTheBaselineBitsOnASoftBody) {
  const SoftBody body{Parameters(softbody_parameters())};
  ASSERT_GT(body.springs().size(), 100U);
  compare_versions(body, 1);
}

TEST(SpringKernels, Avx2GivesTheBaselineBitsWithSomeDampersOff) {
  compare_versions(*partly_damped_cloth(), 1);
}

// n = 64: 23938 springs, above the serial threshold, so two threads take the parallel path.
TEST(SpringKernels, Avx2OnTwoThreadsGivesTheBaselineBitsOnOne) {
  {
    const ScopedKernelThreads probe(2);
    if (kernel_threads() < 2) GTEST_SKIP() << "two kernel threads are not available here";
  }
  compare_versions(Cloth(cloth_with(64)), 2);
}

// The refill checks the row indices of a matrix with the pattern's column starts as it writes
// (BlockPattern::begin_refill): one whose last entry of a column has another row is not
// misfilled but rebuilt to the network's pattern, bitwise the values of a fresh assembly. Also
// where only one of K and D has other rows and the other is given empty (so it is filled by
// additions, not overwritten): the rebuild must start that one again too.
TEST(SpringKernels, RefillRebuildsAMatrixWithOtherRowsInTheSameColumns) {
  const Cloth cloth(cloth_with(8));
  const State s(cloth);
  const auto other_rows = [](const SpMat& fresh) {
    SpMat m = fresh;
    // The first column whose last row is not the matrix's last: moved there, still sorted.
    Eigen::Index c = 0;
    while (m.innerIndexPtr()[m.outerIndexPtr()[c + 1] - 1] == m.rows() - 1) ++c;
    EXPECT_LT(c, m.cols());
    m.innerIndexPtr()[m.outerIndexPtr()[c + 1] - 1] = static_cast<int>(m.rows() - 1);
    EXPECT_NE(std::memcmp(m.innerIndexPtr(), fresh.innerIndexPtr(), sizeof(int) * m.nonZeros()), 0);
    return m;
  };
  enum class Case { both, K_only, D_only };
  for (Stiffness kind : kKinds)
    for (Case which : {Case::both, Case::K_only, Case::D_only}) {
      SCOPED_TRACE(::testing::Message()
                   << "kind " << static_cast<int>(kind) << ", case " << static_cast<int>(which));
      SpMat K, D;
      cloth.force_jacobians(0.0, s.x, s.v, &K, &D, kind);
      SpMat K_other = which == Case::D_only ? SpMat() : other_rows(K);
      SpMat D_other = which == Case::K_only ? SpMat() : other_rows(D);
      cloth.force_jacobians(0.0, s.x, s.v, &K_other, &D_other, kind);
      for (const auto& [refilled, fresh] : {std::pair{&K_other, &K}, std::pair{&D_other, &D}}) {
        ASSERT_EQ(refilled->nonZeros(), fresh->nonZeros());
        EXPECT_EQ(std::memcmp(refilled->innerIndexPtr(), fresh->innerIndexPtr(),
                              sizeof(int) * fresh->nonZeros()),
                  0);
        EXPECT_EQ(std::memcmp(refilled->outerIndexPtr(), fresh->outerIndexPtr(),
                              sizeof(int) * (fresh->outerSize() + 1)),
                  0);
        expect_same_bits(refilled->valuePtr(), fresh->valuePtr(), fresh->nonZeros(), "values");
      }
    }
}

// A hub particle joined to 70 others on a circle (more springs than a chunk of the assembly's
// blocks, so its column takes two), each of those also to its next.
std::unique_ptr<SpringNetwork> star() {
  constexpr int rim = 70;
  NetworkDescription d;
  d.name = "star";
  d.masses = Vec::Constant(rim + 1, 0.1);
  d.rest_positions = Vec::Zero(3 * (rim + 1));
  d.groups = {"springs"};
  for (int q = 1; q <= rim; ++q) {
    const double angle = 2.0 * std::numbers::pi * q / rim;
    d.rest_positions.segment<3>(3 * q) = Vec3(std::cos(angle), std::sin(angle), 0.0);
  }
  for (int q = 1; q <= rim; ++q) {
    const int next = q % rim + 1;
    const double chord =
        (d.rest_positions.segment<3>(3 * next) - d.rest_positions.segment<3>(3 * q)).norm();
    d.springs.push_back({0, q, Spring{100.0, 0.5, 1.0}, 0});
    d.springs.push_back({q, next, Spring{50.0, 0.25, chord}, 0});
  }
  return std::make_unique<SpringNetwork>(Parameters(cloth_parameters()), std::move(d));
}

// A refill of K and D that hold the pattern already (the path that overwrites every value
// without zeroing first) gives bitwise the values of an assembly into empty matrices (zeroed,
// then added to): a stale value (NaN) left anywhere would show. On one thread
// and on two for the cloth above the serial threshold, for every stiffness kind.
TEST(SpringKernels, RefillOverwritesEveryValueWithTheBitsOfAFreshAssembly) {
  const Cloth large(cloth_with(64));
  const SoftBody body{Parameters(softbody_parameters())};
  const std::unique_ptr<SpringNetwork> hub = star();
  const std::unique_ptr<SpringNetwork> renumbered = renumbered_cloth(64);
  const std::pair<const SpringNetwork*, int> cases[] = {
      {&large, 1},    {&large, 2},           {&body, 1},
      {hub.get(), 1}, {renumbered.get(), 1}, {renumbered.get(), 2}};
  for (const auto& [net, threads] : cases) {
    SCOPED_TRACE(::testing::Message() << net->name() << " on " << threads << " threads");
    const State s(*net);
    for (Stiffness kind : kKinds) {
      SCOPED_TRACE(static_cast<int>(kind));
      SpMat K, D;
      net->force_jacobians(0.0, s.x, s.v, &K, &D, kind);
      SpMat K_stale = K, D_stale = D;
      K_stale.coeffs().setConstant(NAN);
      D_stale.coeffs().setConstant(NAN);
      const ScopedKernelThreads scope(threads);
      net->force_jacobians(0.0, s.x, s.v, &K_stale, &D_stale, kind);
      for (const auto& [refilled, fresh] : {std::pair{&K_stale, &K}, std::pair{&D_stale, &D}}) {
        ASSERT_EQ(refilled->nonZeros(), fresh->nonZeros());
        expect_same_bits(refilled->valuePtr(), fresh->valuePtr(), fresh->nonZeros(), "values");
      }
    }
  }
}

// One thread and two (the ranges of particles compute the blocks they read on their own) give
// the same bits, with the cloth's particles in grid order (the blocks' ring wraps around) and
// renumbered (it holds all the springs' blocks).
TEST(SpringKernels, AssemblyGivesTheSameBitsOnOneAndTwoThreads) {
  const Cloth grid(cloth_with(64));
  const std::unique_ptr<SpringNetwork> renumbered = renumbered_cloth(64);
  const SpringNetwork* const networks[] = {&grid, renumbered.get()};
  for (const SpringNetwork* net : networks) {
    const State s(*net);
    expect_same(evaluate(*net, s, kernel_isa(), 1), evaluate(*net, s, kernel_isa(), 2));
  }
}

TEST(SpringKernels, BaselineIsAlwaysAvailable) {
  const KernelIsa chosen = kernel_isa();
  EXPECT_TRUE(set_kernel_isa(KernelIsa::baseline));
  EXPECT_EQ(kernel_isa(), KernelIsa::baseline);
  EXPECT_EQ(kernel_isa_name(KernelIsa::baseline), "baseline");
  set_kernel_isa(chosen);
}

}  // namespace
}  // namespace odestudy
