// What the tests of mechanical systems share: random vectors, the force as a value, and its
// Jacobians by central differences.
#pragma once

#include <Eigen/Dense>

#include <random>

#include "odestudy/problems/problem.hpp"

namespace odestudy::testing {

// Entries uniform in [-scale, scale].
inline Vec uniform(Eigen::Index size, double scale, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vec r(size);
  for (Eigen::Index i = 0; i < size; ++i) r[i] = scale * u(rng);
  return r;
}

inline Vec force(const MechanicalSystem& m, const Vec& x, const Vec& v) {
  Vec f(m.dofs());
  m.force(0.0, x, v, f);
  return f;
}

// Central differences of the force, by columns: d f / d x (wrt_x) or d f / d v.
inline Eigen::MatrixXd finite_difference_jacobian(const MechanicalSystem& m, const Vec& x,
                                                  const Vec& v, bool wrt_x, double step) {
  const Eigen::Index n = m.dofs();
  Eigen::MatrixXd J(n, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    Vec xp = x, xm = x, vp = v, vm = v;
    (wrt_x ? xp : vp)[k] += step;
    (wrt_x ? xm : vm)[k] -= step;
    J.col(k) = (force(m, xp, vp) - force(m, xm, vm)) / (2.0 * step);
  }
  return J;
}

inline double max_abs(const Eigen::MatrixXd& m) {
  return m.cwiseAbs().maxCoeff();
}

}  // namespace odestudy::testing
