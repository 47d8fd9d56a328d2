// Shape measures of a tetrahedron (a, b, c, d) and barycentric coordinates in it.
//
//   volume        V = det[b - a, c - a, d - a] / 6, positive for a positively oriented tet
//   radius ratio  rho = 3 r / R, r = 3 V / (sum of face areas) the inradius, R the circumradius
//                 (centre a + (|u|^2 v x w + |v|^2 w x u + |w|^2 u x v) / (2 u . (v x w)),
//                 u, v, w = b - a, c - a, d - a); 1 for the regular tet, -> 0 for every
//                 degenerate shape (sliver, cap, needle, wedge)
//   dihedral      the angle between the two faces at an edge, pi - angle(n_k, n_l) for the
//                 outward normals of the faces opposite corners k and l; the regular tet has
//                 acos(1/3) = 70.53 degrees at every edge, a sliver angles near 0 and pi
//   aspect        l_max / (2 sqrt 6 r), the longest edge over the inradius scaled so that the
//                 regular tet has 1; large for every degenerate shape
// (J. R. Shewchuk, "What is a good linear finite element?", 2002, for the measures and why
// the radius ratio catches every bad shape while the dihedral angle misses needles.)
//
// Barycentric coordinates of p: w_b = det[p - a, c - a, d - a] / D, w_c = det[b - a, p - a,
// d - a] / D, w_d = det[b - a, c - a, p - a] / D (Cramer's rule, D = det[b - a, c - a, d - a]),
// w_a = 1 - w_b - w_c - w_d, so that p = sum w_i x_i and sum w_i = 1.
#pragma once

#include <Eigen/Core>

#include <array>

namespace odestudy::mesh {

struct TetQuality {
  double volume = 0.0;
  double radius_ratio = 0.0;
  double min_dihedral = 0.0;  // radians
  double aspect = 0.0;
};

double tet_volume(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                  const Eigen::Vector3d& d);

// For V <= 0 (flat or inverted): radius ratio 0, dihedral 0, aspect +infinity.
TetQuality tet_quality(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                       const Eigen::Vector3d& d);

std::array<double, 4> barycentric(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                  const Eigen::Vector3d& d);

}  // namespace odestudy::mesh
