// The plain references of the spring network's kernels (spring_network.hpp): the textbook
// scalar loop over the spring list in mesh order, one spring at a time through the notes'
// formulas in problems/spring.hpp (r = d / L, the 3x3 blocks built as matrices), no colouring,
// no packing, no reuse between springs, one thread. They cover the springs, their dampers and
// gravity (a network without anchors, obstacle or particle forces, such as the default cloth),
// and are compiled into the binary that includes them, beside the kernels they are measured
// against (bench/bench_kernels.cpp) and tested against (tests/test_plain_kernels.cpp).
#pragma once

#include <vector>

#include "odestudy/problems/network/block_pattern.hpp"
#include "odestudy/problems/network/spring_network.hpp"

namespace odestudy::plain {

// f = sum over springs of f_i on i and -f_i on j, + m_p g (0, 0, -1).
inline void force(const std::vector<NetworkSpring>& springs, const Vec& masses, double g, CRef x,
                  CRef v, VRef f) {
  for (Eigen::Index p = 0; p < masses.size(); ++p)
    f.segment<3>(3 * p) = Vec3(0.0, 0.0, -masses[p] * g);
  for (const NetworkSpring& s : springs) {
    const Vec3 fi = spring_force(s.spring, x.segment<3>(3 * s.i), x.segment<3>(3 * s.j),
                                 v.segment<3>(3 * s.i), v.segment<3>(3 * s.j));
    f.segment<3>(3 * s.i) += fi;
    f.segment<3>(3 * s.j) -= fi;
  }
}

// K_ij of one spring for the requested kind (spring block, + damper position block if exact).
inline Mat3 pair_block(const NetworkSpring& s, CRef x, CRef v, Stiffness kind) {
  const Vec3 xi = x.segment<3>(3 * s.i);
  const Vec3 xj = x.segment<3>(3 * s.j);
  Mat3 B = spring_stiffness_block(s.spring, xi, xj, kind == Stiffness::spring_definite);
  if (kind == Stiffness::exact && s.spring.kd > 0.0)
    B += damper_position_block(s.spring, xi, xj, v.segment<3>(3 * s.i), v.segment<3>(3 * s.j));
  return B;
}

// K and D (either may be null) refilled in `pattern`, built from the springs' pairs in list
// order; K and D must hold the pattern already (the fixed-pattern assembly).
inline void assemble(const std::vector<NetworkSpring>& springs, const BlockPattern& pattern, CRef x,
                     CRef v, Stiffness kind, SpMat* K, SpMat* D) {
  if (K != nullptr) K->coeffs().setZero();
  if (D != nullptr) D->coeffs().setZero();
  for (std::size_t s = 0; s < springs.size(); ++s) {
    const NetworkSpring& spring = springs[s];
    if (K != nullptr) pattern.add_pair(*K, s, pair_block(spring, x, v, kind));
    if (D != nullptr && spring.spring.kd > 0.0)
      pattern.add_pair(*D, s,
                       damper_velocity_block(spring.spring, x.segment<3>(3 * spring.i),
                                             x.segment<3>(3 * spring.j)));
  }
}

// out = K p, spring by spring: B (p_j - p_i) on i, its negative on j.
inline void apply_stiffness(const std::vector<NetworkSpring>& springs, CRef x, CRef v,
                            Stiffness kind, CRef p, VRef out) {
  out.setZero();
  for (const NetworkSpring& s : springs) {
    const Vec3 d = pair_block(s, x, v, kind) * (p.segment<3>(3 * s.j) - p.segment<3>(3 * s.i));
    out.segment<3>(3 * s.i) += d;
    out.segment<3>(3 * s.j) -= d;
  }
}

// The pattern the references assemble into: the network's, with spring s as pair s.
inline BlockPattern pattern_of(const SpringNetwork& network) {
  std::vector<std::pair<Eigen::Index, Eigen::Index>> pairs;
  for (const NetworkSpring& s : network.springs()) pairs.emplace_back(s.i, s.j);
  return BlockPattern(network.particles(), pairs);
}

}  // namespace odestudy::plain
