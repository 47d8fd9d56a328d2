#include "odestudy/problems/problem.hpp"

#include <vector>

namespace odestudy {

void MechanicalSystem::apply_stiffness(double t, CRef x, CRef v, Stiffness kind, CRef p,
                                       VRef out) const {
  SpMat K;
  eval_force_jacobians(t, x, v, &K, nullptr, kind);
  out = K * p;
}

void MechanicalProblem::eval_rhs(double t, CRef y, VRef dydt) const {
  const Eigen::Index n = dofs();
  // dydt = [v; M^{-1} f(x, v)]; the force is written straight into the lower half.
  eval_force(t, y.head(n), y.tail(n), dydt.tail(n));
  dydt.tail(n).array() *= inverse_mass().array();
  dydt.head(n) = y.tail(n);
}

void MechanicalProblem::eval_jacobian(double t, CRef y, SpMat& J) const {
  // J = [[0, I], [M^{-1} K, M^{-1} D]], fixed DOFs have zero rows below.
  const Eigen::Index n = dofs();
  SpMat K, D;
  eval_force_jacobians(t, y.head(n), y.tail(n), &K, &D, Stiffness::exact);
  const Vec& w = inverse_mass();
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(static_cast<std::size_t>(n + K.nonZeros() + D.nonZeros()));
  for (Eigen::Index i = 0; i < n; ++i) entries.emplace_back(i, n + i, 1.0);
  for (int k = 0; k < K.outerSize(); ++k)
    for (SpMat::InnerIterator it(K, k); it; ++it)
      if (w[it.row()] != 0.0)
        entries.emplace_back(n + it.row(), it.col(), w[it.row()] * it.value());
  for (int k = 0; k < D.outerSize(); ++k)
    for (SpMat::InnerIterator it(D, k); it; ++it)
      if (w[it.row()] != 0.0)
        entries.emplace_back(n + it.row(), n + it.col(), w[it.row()] * it.value());
  J.resize(2 * n, 2 * n);
  J.setFromTriplets(entries.begin(), entries.end());
}

}  // namespace odestudy
