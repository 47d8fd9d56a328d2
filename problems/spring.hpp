// One spring with damper between point masses i and j, exactly as in the notes
// (lecture "Feder-Masse-Systeme", "Eine einzelne Feder (mit Dämpfer)"):
//
//   d = x_j - x_i,  L = |d|,  r = d / L
//   f_i = ks (L - l0) / s * r  +  kd ((v_j - v_i) . r) r,    f_j = -f_i
//
// with s = 1 for the `absolute` law and s = l0 for the notes' alternative `strain` law (the
// stretch divided by the rest length). Potential: ks/(2 s) (L - l0)^2. Momentum is conserved
// because f_j = -f_i.
//
// Jacobian blocks (3x3), derived as in the notes ("Berechnung der Steifigkeitsmatrix"):
//   K_ij = df_i/dx_j = k [ (1 - l0/L) (I - r r^T) + r r^T ],   k = ks / s
//   K_ii = -K_ij,  K_ji = K_ij,  K_jj = K_ii              (the notes' four blocks)
// The damper adds  df_i/dv_j = kd r r^T  (D_ij; D_ii = -D_ij), and, because r depends on the
// positions, a non-symmetric position term
//   df_i/dx_j (damper) = kd / L [ r u^T P + (u . r) P ],   u = v_j - v_i,  P = I - r r^T.
// The exact tangent stiffness is the sum; the notes' K is the spring part alone.
//
// Definiteness: for a compressed spring (L < l0) the transverse factor (1 - l0/L) is negative
// and K is indefinite. The usual fix (used by implicit cloth solvers) clamps it at zero, which
// keeps -K positive semi-definite and M - h^2 K symmetric positive definite.
#pragma once

#include <Eigen/Core>

namespace odestudy {

enum class SpringLaw { absolute, strain };

struct Spring {
  double ks = 0.0;  // stiffness
  double kd = 0.0;  // damper coefficient along the spring
  double l0 = 1.0;  // rest length
  SpringLaw law = SpringLaw::absolute;

  // Effective stiffness k = ks / s.
  double k() const { return law == SpringLaw::strain ? ks / l0 : ks; }
};

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// Force on mass i (the force on j is its negative).
inline Vec3 spring_force(const Spring& s, const Vec3& xi, const Vec3& xj, const Vec3& vi,
                         const Vec3& vj) {
  const Vec3 d = xj - xi;
  const double L = d.norm();
  const Vec3 r = d / L;
  // f_i = k (L - l0) r + kd ((v_j - v_i) . r) r
  return (s.k() * (L - s.l0) + s.kd * (vj - vi).dot(r)) * r;
}

// Potential energy stored in the spring.
inline double spring_potential(const Spring& s, const Vec3& xi, const Vec3& xj) {
  const double stretch = (xj - xi).norm() - s.l0;
  return 0.5 * s.k() * stretch * stretch;
}

// K_ij = df_i/dx_j of the spring force alone (symmetric). With `definite`, the transverse
// factor is clamped at zero for compressed springs.
inline Mat3 spring_stiffness_block(const Spring& s, const Vec3& xi, const Vec3& xj, bool definite) {
  const Vec3 d = xj - xi;
  const double L = d.norm();
  const Vec3 r = d / L;
  double transverse = 1.0 - s.l0 / L;
  if (definite && transverse < 0.0) transverse = 0.0;
  const Mat3 rrT = r * r.transpose();
  // k [ (1 - l0/L) (I - r r^T) + r r^T ]
  return s.k() * (transverse * (Mat3::Identity() - rrT) + rrT);
}

// df_i/dx_j of the damper force (non-symmetric), kd / L [ r u^T P + (u . r) P ].
inline Mat3 damper_position_block(const Spring& s, const Vec3& xi, const Vec3& xj, const Vec3& vi,
                                  const Vec3& vj) {
  const Vec3 d = xj - xi;
  const double L = d.norm();
  const Vec3 r = d / L;
  const Vec3 u = vj - vi;
  const Mat3 P = Mat3::Identity() - r * r.transpose();
  return s.kd / L * (r * (u.transpose() * P) + u.dot(r) * P);
}

// D_ij = df_i/dv_j = kd r r^T.
inline Mat3 damper_velocity_block(const Spring& s, const Vec3& xi, const Vec3& xj) {
  const Vec3 r = (xj - xi).normalized();
  return s.kd * r * r.transpose();
}

}  // namespace odestudy
