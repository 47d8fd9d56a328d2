// The spring network's kernels against their plain references (problems/network/
// plain_kernels.hpp), on the cloth in a stirred state, for every stiffness kind: equal to
// round-off, so that bench_kernels compares two computations of the same numbers.
//
// Bound: each reference and each kernel computes a spring's contribution through at most 24
// roundings along any path (differences, the squared length, the square root, one or four
// divisions, products and sums of at most three terms), each bounded by eps times the spring's
// scale S_s (force k (L + l0) + kd |u|; block k (1 + l0 / L) + 3 kd |u| / L; product the block
// scale times |p_j - p_i|_1; damping kd), so the two differ by at most 48 eps S_s a spring.
// A particle (or block row) then sums the contributions of its deg_p springs, each sum rounded
// once per addition in either computation: 2 deg_p eps sum_s S_s more. Total, per entry of
// particle p: (48 + 2 deg_p) eps sum over p's springs of S_s.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "odestudy/problems/cloth/cloth.hpp"
#include "odestudy/problems/network/plain_kernels.hpp"

namespace odestudy {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

struct Scene {
  Cloth cloth;
  Vec x, v, p;
  explicit Scene(int n) : cloth(parameters(n)) {
    const Eigen::Index dofs = cloth.dofs();
    x = cloth.rest_positions();
    v.resize(dofs);
    p.resize(dofs);
    for (Eigen::Index k = 0; k < dofs; ++k) {
      // Stretched and compressed springs (both signs of the transverse factor), moving.
      x[k] += 0.2 * cloth.spacing() * std::sin(1.3 * static_cast<double>(k));
      v[k] = std::cos(0.7 * static_cast<double>(k));
      p[k] = std::sin(0.11 * static_cast<double>(k));
    }
  }
  static Parameters parameters(int n) {
    Parameters q(cloth_parameters());
    q.set("n", std::to_string(n));
    return q;
  }
};

// The scales of the bound, per spring, for the three kernels and for D.
struct Scales {
  double force, block, product, damping;
};
Scales scales(const NetworkSpring& s, CRef x, CRef v, CRef p) {
  const double L = (x.segment<3>(3 * s.j) - x.segment<3>(3 * s.i)).norm();
  const double u = (v.segment<3>(3 * s.j) - v.segment<3>(3 * s.i)).norm();
  const double k = s.spring.k();
  const double block = k * (1.0 + s.spring.l0 / L) + 3.0 * s.spring.kd * u / L;
  return {k * (L + s.spring.l0) + s.spring.kd * u, block,
          block * (p.segment<3>(3 * s.j) - p.segment<3>(3 * s.i)).lpNorm<1>(), s.spring.kd};
}

// Per particle: (48 + 2 deg_p) eps sum over its springs of the chosen scale.
Vec bounds(const Scene& s, double Scales::*which) {
  const auto n = s.cloth.particles();
  Vec sum = Vec::Zero(n);
  Vec degree = Vec::Zero(n);
  for (const NetworkSpring& spring : s.cloth.springs()) {
    const double scale = scales(spring, s.x, s.v, s.p).*which;
    for (Eigen::Index q : {spring.i, spring.j}) {
      sum[q] += scale;
      degree[q] += 1.0;
    }
  }
  return ((48.0 + 2.0 * degree.array()) * kEps * sum.array()).matrix();
}

// Every entry of a per-particle vector within its particle's bound; counts the entries
// checked so that the test cannot pass on nothing.
void expect_close(const Vec& ours, const Vec& plain, const Vec& bound) {
  ASSERT_EQ(ours.size(), plain.size());
  for (Eigen::Index k = 0; k < ours.size(); ++k)
    ASSERT_LE(std::abs(ours[k] - plain[k]), bound[k / 3]) << "entry " << k;
}

// The same for matrices with one pattern, entry by entry, the bound of the entry's row particle.
void expect_close(const SpMat& ours, const SpMat& plain, const Vec& bound) {
  ASSERT_EQ(ours.nonZeros(), plain.nonZeros());
  double largest = 0.0;
  for (Eigen::Index c = 0; c < ours.outerSize(); ++c) {
    SpMat::InnerIterator a(ours, c), b(plain, c);
    for (; a && b; ++a, ++b) {
      ASSERT_EQ(a.row(), b.row());
      ASSERT_LE(std::abs(a.value() - b.value()), bound[a.row() / 3])
          << "entry (" << a.row() << ", " << c << ")";
      largest = std::max(largest, std::abs(a.value()));
    }
  }
  EXPECT_GT(largest, 0.0);
}

TEST(PlainKernels, KernelsEqualThePlainReferencesToRoundOff) {
  const Scene s(24);
  const SpringNetwork& net = s.cloth;
  const Eigen::Index dofs = net.dofs();
  Vec ours(dofs), plain(dofs);
  net.force(0.0, s.x, s.v, ours);
  plain::force(net.springs(), net.masses(), net.gravity(), s.x, s.v, plain);
  expect_close(ours, plain, bounds(s, &Scales::force));

  const BlockPattern pattern = plain::pattern_of(net);
  for (Stiffness kind : {Stiffness::exact, Stiffness::spring, Stiffness::spring_definite}) {
    SCOPED_TRACE(static_cast<int>(kind));
    net.apply_stiffness(0.0, s.x, s.v, kind, s.p, ours);
    plain::apply_stiffness(net.springs(), s.x, s.v, kind, s.p, plain);
    expect_close(ours, plain, bounds(s, &Scales::product));

    SpMat K, D;
    net.force_jacobians(0.0, s.x, s.v, &K, &D, kind);
    SpMat K_plain = pattern.pattern(), D_plain = pattern.pattern();
    plain::assemble(net.springs(), pattern, s.x, s.v, kind, &K_plain, &D_plain);
    expect_close(K, K_plain, bounds(s, &Scales::block));
    expect_close(D, D_plain, bounds(s, &Scales::damping));
  }
}

// The scene is not special: it has compressed springs (where spring_definite clamps) and
// stretched ones, so every branch of the blocks is compared.
TEST(PlainKernels, SceneHasCompressedAndStretchedSprings) {
  const Scene s(24);
  int compressed = 0, stretched = 0;
  for (const NetworkSpring& spring : s.cloth.springs()) {
    const double L = (s.x.segment<3>(3 * spring.j) - s.x.segment<3>(3 * spring.i)).norm();
    (L < spring.spring.l0 ? compressed : stretched) += 1;
  }
  EXPECT_GT(compressed, 100);
  EXPECT_GT(stretched, 100);
}

}  // namespace
}  // namespace odestudy
