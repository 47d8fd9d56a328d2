// The fastest mode of a mechanical system M x'' = f(x, v), linearized at a state (x, v):
//
//   M dx'' = K dx + D dx',   K = df/dx (the conservative part, Stiffness::spring),  D = df/dv.
//
// Without damping the modes are the eigenvectors of the generalized problem -K u = omega^2 M u.
// With the diagonal mass matrix it is the symmetric standard problem
//
//   S q = omega^2 q,   S = -M^{-1/2} K M^{-1/2}   (on the free DOFs; fixed DOFs, inverse mass 0,
//                                                  are removed, not given a huge mass),
//
// with the physical mode shape u = M^{-1/2} q. omega_max^2 is the largest eigenvalue of S. It
// is found by Spectra's SymEigsSolver (implicitly restarted Lanczos, largest algebraic
// eigenvalue) on the sparse S; tiny systems use a dense solver and, should Lanczos not
// converge, power iteration is the fallback (S + sigma I with a Gershgorin shift sigma, so that
// the largest algebraic eigenvalue is the one of largest magnitude).
//
// The damping rate of that mode is the Rayleigh quotient c = -q^T M^{-1/2} D M^{-1/2} q: the
// mode obeys a'' + c a' + omega^2 a = 0 to the extent that D is (nearly) diagonal in the modal
// basis (exact for a single spring, and for proportional damping D = alpha K), so its
// eigenvalue in the first-order form is s = -c/2 + i sqrt(omega^2 - c^2/4), damping ratio
// zeta = c / (2 omega).
#pragma once

#include <string>

#include "odestudy/problems/problem.hpp"

namespace odestudy {

struct FastestMode {
  double omega = 0.0;         // omega_max [rad/s]
  double damping_rate = 0.0;  // c = 2 zeta omega [1/s]
  Vec shape;                  // u = M^{-1/2} q over all DOFs (0 on fixed ones), |q| = 1
  Eigen::Index free_dofs = 0;
  std::string method;   // "Spectra SymEigsSolver", "dense", "power iteration"
  long iterations = 0;  // Lanczos restarts or power iterations (0 for dense)

  double damping_ratio() const { return omega > 0.0 ? damping_rate / (2.0 * omega) : 0.0; }
};

// The fastest mode at (t, x, v). Throws std::invalid_argument if m has no force Jacobians.
FastestMode fastest_mode(const MechanicalSystem& m, double t, CRef x, CRef v);

// The fastest mode of p's mechanical view at its initial state (t = 0).
FastestMode fastest_mode(const Problem& p);

}  // namespace odestudy
