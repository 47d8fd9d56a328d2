#include "odestudy/integrators/stage_newton.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>

namespace odestudy {

std::vector<ParameterSpec> StageNewton::options() {
  return {ParameterSpec::positive("newton_tol", 1e-10,
                                  "Newton converged when |dz|_inf <= tol (1 + |z|_inf)"),
          ParameterSpec::integer("newton_max", 20, 1, 1000, "Newton iteration cap per step"),
          ParameterSpec::choice("jacobian", {"auto", "finite-difference"}, 0,
                                "auto: analytic when the problem has one")};
}

StageNewton::StageNewton(const Parameters& o)
    : tol_(o.real("newton_tol")),
      max_iterations_(o.integer("newton_max")),
      finite_differences_(o.choice("jacobian") == "finite-difference") {}

void StageNewton::init(const Problem& p, Eigen::Index n) {
  for (Vec* v : {&u_, &fu_, &g_, &dz_, &fd_u_, &fd_f_}) v->resize(n);
  identity_.resize(n, n);
  identity_.setIdentity();
  if (finite_differences_ || !p.has_jacobian()) fd_dense_.resize(n, n);
  dense_ = n <= kDenseLimit;
  if (dense_) {
    dense_A_.resize(n, n);
    dense_lu_ = Eigen::PartialPivLU<Eigen::MatrixXd>(n);
  }
  analyzed_ = false;
  pattern_nnz_ = -1;
}

void StageNewton::jacobian(const Problem& p, double t, const Vec& u) {
  if (!finite_differences_ && p.jacobian(t, u, J_)) return;
  // Forward differences, column by column: J e_j ~ (f(u + d_j e_j) - f(u)) / d_j with
  // d_j = sqrt(eps) max(1, |u_j|). fu_ holds f(t, u).
  const double root_eps = std::sqrt(std::numeric_limits<double>::epsilon());
  fd_u_ = u;
  for (Eigen::Index j = 0; j < u.size(); ++j) {
    const double d = root_eps * std::max(1.0, std::abs(u[j]));
    fd_u_[j] = u[j] + d;
    p.rhs(t, fd_u_, fd_f_);
    fd_dense_.col(j) = (fd_f_ - fu_) / d;
    fd_u_[j] = u[j];
  }
  J_ = fd_dense_.sparseView();
}

StepStatus StageNewton::solve(const Problem& p, double t, double h, double theta, const Vec& y,
                              Vec& z, StepStats& stats) {
  const double ts = t + theta * h;
  z = y;  // predictor: the old state
  for (long it = 1; it <= max_iterations_; ++it) {
    u_ = y + theta * (z - y);  // stage value u = y + theta (z - y)
    p.rhs(ts, u_, fu_);
    g_ = z - y - h * fu_;  // G(z) = z - y - h f(ts, u)
    jacobian(p, ts, u_);
    // dG/dz = I - theta h J; small systems take a dense LU (a sparse LU's bookkeeping costs
    // far more than the arithmetic of a 12 x 12 matrix), larger ones a sparse LU.
    if (dense_) {
      dense_A_.setIdentity();
      dense_A_ -= (theta * h) * J_;
      dense_lu_.compute(dense_A_);
      ++stats.linear_solves;
      if (!(dense_lu_.matrixLU().diagonal().cwiseAbs().minCoeff() > 0.0)) {
        stats.message = fmt::format("Newton iteration {}: I - {:g} h J is singular", it, theta);
        return StepStatus::linear_solve_failed;
      }
      dz_ = dense_lu_.solve(-g_);
    } else {
      A_ = identity_ - (theta * h) * J_;
      if (!analyzed_ || A_.nonZeros() != pattern_nnz_) {
        lu_.analyzePattern(A_);
        analyzed_ = true;
        pattern_nnz_ = A_.nonZeros();
      }
      lu_.factorize(A_);
      ++stats.linear_solves;
      if (lu_.info() != Eigen::Success) {
        stats.message = fmt::format("Newton iteration {}: sparse LU of I - {:g} h J failed ({})",
                                    it, theta, lu_.lastErrorMessage());
        return StepStatus::linear_solve_failed;
      }
      dz_ = lu_.solve(-g_);
    }
    z += dz_;
    ++stats.newton_iterations;
    const double step = dz_.lpNorm<Eigen::Infinity>();
    stats.last_residual = step;
    if (!std::isfinite(step)) {
      stats.message = fmt::format("Newton iteration {} produced a non-finite update", it);
      return StepStatus::nonlinear_solve_failed;
    }
    if (step <= tol_ * (1.0 + z.lpNorm<Eigen::Infinity>())) return StepStatus::ok;
  }
  stats.message = fmt::format(
      "Newton did not converge in {} iterations: the last update |dz|_inf = {:.3e} exceeds "
      "newton_tol (1 + |z|_inf) = {:.3e}; the residual |G(z)|_inf before it was {:.3e}",
      max_iterations_, stats.last_residual, tol_ * (1.0 + z.lpNorm<Eigen::Infinity>()),
      g_.lpNorm<Eigen::Infinity>());
  return StepStatus::nonlinear_solve_failed;
}

void ThetaMethod::init(const Problem& p, double /*t0*/, const Vec& y0) {
  newton_.init(p, y0.size());
  z_.resize(y0.size());
}

StepStatus ThetaMethod::step(const Problem& p, double t, double h, Vec& y, StepStats& stats) {
  const StepStatus s = newton_.solve(p, t, h, theta_, y, z_, stats);
  if (s == StepStatus::ok) y = z_;
  return s;
}

}  // namespace odestudy
