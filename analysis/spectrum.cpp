#include "odestudy/analysis/spectrum.hpp"

#include <Spectra/MatOp/SparseSymMatProd.h>
#include <Spectra/SymEigsSolver.h>
#include <Eigen/Eigenvalues>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace odestudy {

namespace {

// Below this many free DOFs a dense eigensolver is cheaper than Lanczos (and Spectra needs
// nev < ncv <= n anyway).
constexpr Eigen::Index kDenseLimit = 32;
constexpr double kTolerance = 1e-12;
constexpr long kPowerIterations = 100000;

struct Eigenpair {
  double value = 0.0;
  Vec vector;
  std::string method;
  long iterations = 0;
};

Eigenpair largest_dense(const SpMat& S) {
  const Eigen::MatrixXd dense(S);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(dense);
  const Eigen::Index last = S.rows() - 1;  // eigenvalues are sorted increasingly
  return {solver.eigenvalues()[last], solver.eigenvectors().col(last), "dense", 0};
}

// Power iteration on S + sigma I, sigma = max row sum of |S| (Gershgorin): every eigenvalue of
// the shifted matrix is >= 0, so the dominant one is lambda_max + sigma.
Eigenpair largest_power(const SpMat& S) {
  double sigma = 0.0;
  for (Eigen::Index r = 0; r < S.rows(); ++r) sigma = std::max(sigma, S.row(r).cwiseAbs().sum());
  Vec q = Vec::Ones(S.rows()).normalized();
  Vec next(S.rows());
  double value = 0.0;
  long it = 0;
  for (; it < kPowerIterations; ++it) {
    next = S * q + sigma * q;
    const double updated = q.dot(next);  // Rayleigh quotient of the shifted matrix
    q = next.normalized();
    if (std::abs(updated - value) <= kTolerance * std::abs(updated)) {
      value = updated;
      break;
    }
    value = updated;
  }
  return {value - sigma, q, "power iteration", it};
}

Eigenpair largest_lanczos(const SpMat& S) {
  Spectra::SparseSymMatProd<double> op(S);
  const Eigen::Index ncv = std::min<Eigen::Index>(S.rows(), 20);
  Spectra::SymEigsSolver<Spectra::SparseSymMatProd<double>> eigs(op, 1, ncv);
  eigs.init();
  eigs.compute(Spectra::SortRule::LargestAlge, 1000, kTolerance);
  if (eigs.info() != Spectra::CompInfo::Successful) return largest_power(S);
  return {eigs.eigenvalues()[0], eigs.eigenvectors().col(0), "Spectra SymEigsSolver",
          static_cast<long>(eigs.num_iterations())};
}

// B restricted to the free DOFs and scaled, -W B W with W = diag(sqrt(w)): the matrix whose
// eigenvalues are omega^2 (for B = K) or whose Rayleigh quotients are damping rates (B = D).
SpMat scaled_free_block(const SpMat& B, const Vec& sqrt_w, const std::vector<Eigen::Index>& slot,
                        Eigen::Index free_dofs) {
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(static_cast<std::size_t>(B.nonZeros()));
  for (int k = 0; k < B.outerSize(); ++k)
    for (SpMat::InnerIterator it(B, k); it; ++it) {
      const Eigen::Index r = slot[static_cast<std::size_t>(it.row())];
      const Eigen::Index c = slot[static_cast<std::size_t>(it.col())];
      if (r >= 0 && c >= 0)
        entries.emplace_back(r, c, -sqrt_w[it.row()] * it.value() * sqrt_w[it.col()]);
    }
  SpMat S(free_dofs, free_dofs);
  S.setFromTriplets(entries.begin(), entries.end());
  return S;
}

}  // namespace

FastestMode fastest_mode(const MechanicalSystem& m, double t, CRef x, CRef v) {
  SpMat K, D;
  if (!m.force_jacobians(t, x, v, &K, &D, Stiffness::spring))
    throw std::invalid_argument("the fastest mode needs the force Jacobians K and D");
  const Vec& w = m.inverse_mass();
  const Vec sqrt_w = w.cwiseSqrt();
  std::vector<Eigen::Index> slot(static_cast<std::size_t>(w.size()), -1);
  Eigen::Index free_dofs = 0;
  for (Eigen::Index i = 0; i < w.size(); ++i)
    if (w[i] > 0.0) slot[static_cast<std::size_t>(i)] = free_dofs++;

  FastestMode mode;
  mode.free_dofs = free_dofs;
  mode.shape = Vec::Zero(w.size());
  if (free_dofs == 0) {
    mode.method = "none (no free DOFs)";
    return mode;
  }
  SpMat S = scaled_free_block(K, sqrt_w, slot, free_dofs);
  const SpMat St = S.transpose();
  S = 0.5 * (S + St);  // K is symmetric; this removes rounding asymmetry only
  const Eigenpair top = free_dofs <= kDenseLimit ? largest_dense(S) : largest_lanczos(S);
  mode.omega = std::sqrt(std::max(top.value, 0.0));
  mode.method = top.method;
  mode.iterations = top.iterations;
  const SpMat C = scaled_free_block(D, sqrt_w, slot, free_dofs);
  mode.damping_rate = top.vector.dot(C * top.vector);  // c = -q^T W D W q
  for (Eigen::Index i = 0; i < w.size(); ++i) {
    const Eigen::Index s = slot[static_cast<std::size_t>(i)];
    if (s >= 0) mode.shape[i] = sqrt_w[i] * top.vector[s];
  }
  return mode;
}

FastestMode fastest_mode(const Problem& p) {
  const MechanicalSystem* m = p.mechanical();
  if (m == nullptr)
    throw std::invalid_argument(std::string(p.name()) + " has no mechanical (x'') view");
  const Vec y = p.initial_state();
  Vec x(m->dofs()), v(m->dofs());
  m->split(y, x, v);
  return fastest_mode(*m, 0.0, x, v);
}

}  // namespace odestudy
