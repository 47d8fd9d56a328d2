#include "odestudy/integrators/stage_newton.hpp"

#include <fmt/format.h>
#include <Eigen/UmfPackSupport>

#include <algorithm>
#include <cmath>
#include <limits>

namespace odestudy {

std::vector<ParameterSpec> StageNewton::options() {
  return {ParameterSpec::positive("newton_tol", 1e-10,
                                  "Newton converged when |dz|_inf <= tol (1 + |z|_inf)"),
          ParameterSpec::integer("newton_max", 100, 1, 1000, "Newton iteration cap per step"),
          ParameterSpec::choice("jacobian", {"auto", "finite-difference"}, 0,
                                "auto: analytic when the problem has one"),
          ParameterSpec::choice("newton_system", {"auto", "full"}, 0,
                                "auto: the velocity block (M - theta h D - theta^2 h^2 K) dv = "
                                "-M g_v - theta h K g_x on mechanical problems with K and D; "
                                "full: always the 2n system (I - theta h J) dz = -G"),
          ParameterSpec::choice(
              "newton_line_search", {"auto", "potential", "armijo", "none"}, 0,
              "potential: descent on the incremental potential with a definite Hessian "
              "(mechanical problems with a potential); auto: potential where the problem has "
              "one, else none; armijo: backtrack until |S G|^2 decreases sufficiently; none: "
              "plain Newton, every full step taken"),
          ParameterSpec::choice("newton_predictor", {"old-state", "extrapolate"}, 0,
                                "the first iterate: old-state z = y_k (its first Newton step is "
                                "the linearized step); extrapolate z = y_k + (h / h_{k-1}) "
                                "(y_k - y_{k-1}) after the first step")};
}

struct StageNewton::SparseLuOfBlock {
  Eigen::UmfPackLU<SpMat> lu;
};

StageNewton::~StageNewton() = default;

StageNewton::StageNewton(const Parameters& o)
    : tol_(o.real("newton_tol")),
      max_iterations_(o.integer("newton_max")),
      finite_differences_(o.choice("jacobian") == "finite-difference"),
      full_system_(o.choice("newton_system") == "full"),
      line_search_(o.choice("newton_line_search") == "armijo"),
      globalization_(o.choice("newton_line_search") == "potential" ? Globalization::potential
                     : o.choice("newton_line_search") == "auto"    ? Globalization::automatic
                     : line_search_                                ? Globalization::merit
                                                                   : Globalization::none),
      block_lu_(std::make_unique<SparseLuOfBlock>()) {}

namespace {

// Can p take the incremental potential's descent: a MechanicalProblem (y = [x; v]) with
// force Jacobians and a potential, and the velocity block solved?
std::optional<std::string> potential_unavailable(const Problem& p, bool full_system,
                                                 bool finite_differences) {
  const MechanicalSystem* m = p.mechanical();
  if (m == nullptr || dynamic_cast<const MechanicalProblem*>(&p) == nullptr ||
      !m->has_force_jacobians())
    return "newton_line_search=potential needs a mechanical problem (y = [x; v]) with force "
           "Jacobians";
  if (full_system || finite_differences)
    return "newton_line_search=potential needs the velocity block (newton_system=auto, "
           "jacobian=auto)";
  if (!m->potential(p.initial_state().head(m->dofs())))
    return "newton_line_search=potential needs a force of the form -grad U(x) + D(x) v; this "
           "problem has no potential";
  return std::nullopt;
}

}  // namespace

std::optional<std::string> StageNewton::not_applicable(const Problem& p) const {
  if (globalization_ != Globalization::potential) return std::nullopt;
  return potential_unavailable(p, full_system_, finite_differences_);
}

void StageNewton::init(const Problem& p, Eigen::Index n) {
  for (Vec* v : {&u_, &fu_, &g_, &dz_, &fd_u_, &fd_f_, &trial_}) v->resize(n);
  identity_.resize(n, n);
  identity_.setIdentity();
  if (finite_differences_ || !p.has_jacobian()) fd_dense_.resize(n, n);
  // The velocity block needs y = [x; v] and f = [v; M^-1 f(t, x, v)], which is what a
  // MechanicalProblem is (a mechanical view with its own split, like the rotating field's,
  // takes the full system), and the exact K and D.
  const MechanicalSystem* m = p.mechanical();
  split_ =
      m != nullptr && dynamic_cast<const MechanicalProblem*>(&p) != nullptr && 2 * m->dofs() == n;
  velocity_block_ = split_ && !full_system_ && !finite_differences_ && m->has_force_jacobians();
  const Eigen::Index unknowns = velocity_block_ ? m->dofs() : n;
  if (velocity_block_) {
    const Vec& w = m->inverse_mass();
    mass_ = (w.array() > 0.0).select(w.array().inverse(), 0.0).matrix();
    b_v_.resize(unknowns);
    k_g_.resize(unknowns);
    K_ = SpMat();
    D_ = SpMat();
  }
  potential_ =
      velocity_block_ &&
      (globalization_ == Globalization::potential || globalization_ == Globalization::automatic) &&
      !potential_unavailable(p, full_system_, finite_differences_);
  if (potential_) {
    for (Vec* v : {&w_, &grad_, &dw_, &w_trial_, &w_probe_, &d_w_}) v->resize(unknowns);
    simplified_.resize(n);
    K_definite_ = SpMat();
    A_definite_ = ImplicitSystemMatrix();
  }
  dense_ = unknowns <= kDenseLimit;
  if (dense_) {
    dense_A_.resize(unknowns, unknowns);
    dense_lu_ = Eigen::PartialPivLU<Eigen::MatrixXd>(unknowns);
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

StepStatus StageNewton::solve_full(double theta, double h, long it, StepStats& stats) {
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
    return StepStatus::ok;
  }
  A_ = identity_ - (theta * h) * J_;
  if (!analyzed_ || A_.nonZeros() != pattern_nnz_) {
    lu_.analyzePattern(A_);
    analyzed_ = true;
    pattern_nnz_ = A_.nonZeros();
  }
  lu_.factorize(A_);
  ++stats.linear_solves;
  if (lu_.info() != Eigen::Success) {
    stats.message = fmt::format("Newton iteration {}: sparse LU of I - {:g} h J failed ({})", it,
                                theta, lu_.lastErrorMessage());
    return StepStatus::linear_solve_failed;
  }
  dz_ = lu_.solve(-g_);
  return StepStatus::ok;
}

bool StageNewton::factorize_velocity_block() {
  const SpMat& A = A_v_.matrix();
  if (dense_) {
    dense_A_.setZero();
    for (Eigen::Index col = 0; col < A.outerSize(); ++col)
      for (SpMat::InnerIterator e(A, col); e; ++e) dense_A_(e.row(), e.col()) = e.value();
    dense_lu_.compute(dense_A_);
    return dense_lu_.matrixLU().diagonal().cwiseAbs().minCoeff() > 0.0;
  }
  block_lu_->lu.factorize(A);
  return block_lu_->lu.info() == Eigen::Success;
}

StepStatus StageNewton::solve_velocity_block(const MechanicalSystem& m, double ts, double theta_h,
                                             long it, StepStats& stats) {
  const Eigen::Index n = m.dofs();
  m.force_jacobians(ts, u_.head(n), u_.tail(n), &K_, &D_, Stiffness::exact);
  // The pattern's maps and symbolic analysis, once (again only if the problem rebuilt K or
  // D with another pattern, which allocates).
  if (!analyzed_ || !A_v_.patterns_unchanged(K_, &D_)) {
    K_.makeCompressed();
    D_.makeCompressed();
    A_v_.build(K_, &D_, m.inverse_mass());
    if (!dense_) block_lu_->lu.analyzePattern(A_v_.matrix());
    analyzed_ = true;
  }
  A_v_.fill(theta_h, K_, &D_);  // M - theta h D - theta^2 h^2 K, fixed DOFs: identity
  ++stats.linear_solves;
  if (!factorize_velocity_block()) {
    stats.message =
        fmt::format("Newton iteration {}: the LU of M - {:g} D - {:g} K failed (singular)", it,
                    theta_h, theta_h * theta_h);
    return StepStatus::linear_solve_failed;
  }
  velocity_block_step(theta_h, dz_);
  return StepStatus::ok;
}

void StageNewton::velocity_block_step(double theta_h, Vec& dz) {
  // b = -M g_v - theta h K g_x on free DOFs, -g_v (= 0) on fixed ones
  const Eigen::Index n = mass_.size();
  const auto g_x = g_.head(n);
  const auto g_v = g_.tail(n);
  k_g_.noalias() = K_ * g_x;
  b_v_ = (mass_.array() > 0.0).select(-mass_.cwiseProduct(g_v) - theta_h * k_g_, -g_v);
  if (dense_) {
    dz.tail(n) = dense_lu_.solve(b_v_);
  } else {
    dz.tail(n) = block_lu_->lu.solve(b_v_);
  }
  dz.head(n) = -g_x + theta_h * dz.tail(n);  // dx = -g_x + theta h dv
}

double StageNewton::incremental_potential(const MechanicalSystem& m, CRef x, CRef v, double s,
                                          CRef w, double* noise) {
  // fixed DOFs: mass 0 and w = x there, so neither the inertia nor the damper term sees them
  d_w_ = w - x - s * v;
  const double inertia = 0.5 * mass_.dot(d_w_.cwiseProduct(d_w_)) / (s * s);
  d_w_ = w - x;
  k_g_.noalias() = D_ * d_w_;
  const double dissipation = -0.5 * d_w_.dot(k_g_) / s;
  const double u = m.potential(w).value_or(std::numeric_limits<double>::quiet_NaN());
  // The rounding error of sums over the DOFs: at most dofs eps times the sum of the terms'
  // magnitudes (to first order; N. J. Higham, "Accuracy and Stability of Numerical
  // Algorithms", 2nd ed., SIAM 2002, sec. 4.2), the terms' sums standing in for them.
  if (noise != nullptr)
    *noise = static_cast<double>(x.size()) * std::numeric_limits<double>::epsilon() *
             (std::abs(inertia) + std::abs(u) + std::abs(dissipation));
  return inertia + u + dissipation;
}

void StageNewton::potential_gradient(CRef x, CRef v, double s) {
  // s^2 grad E(w) = M (w - x - s v) - s^2 f(w, (w - x) / s), and f is linear in v with D at
  // w: f(w, (w - x) / s) = M a_u + D ((w - x) / s - v_u), a_u = M^-1 f(u) the iterate's.
  const Eigen::Index n = x.size();
  const auto v_u = u_.tail(n);
  const auto a_u = fu_.tail(n);
  d_w_ = w_ - x - s * v_u;
  grad_.noalias() = D_ * d_w_;
  grad_ = (mass_.array() > 0.0)
              .select((mass_.cwiseProduct(w_ - x - s * v) - (s * s) * mass_.cwiseProduct(a_u) -
                       s * grad_) /
                          (s * s),
                      0.0);
}

double StageNewton::scaled_squared_norm(const Vec& dz, double theta_h) {
  const Eigen::Index n = dz.size() / 2;
  return dz.head(n).squaredNorm() / (theta_h * theta_h) + dz.tail(n).squaredNorm();
}

StepStatus StageNewton::definite_direction(const MechanicalSystem& m, double ts, double s, long it,
                                           StepStats& stats) {
  const Eigen::Index n = m.dofs();
  m.force_jacobians(ts, u_.head(n), u_.tail(n), &K_definite_, nullptr, Stiffness::spring_definite);
  if (!A_definite_.built() || !A_definite_.patterns_unchanged(K_definite_, &D_)) {
    K_definite_.makeCompressed();
    A_definite_.build(K_definite_, &D_, m.inverse_mass());
    cholesky_.analyze(A_definite_.matrix());
  }
  A_definite_.fill(s, K_definite_, &D_);  // M - s D - s^2 K_definite, fixed DOFs: identity
  ++stats.linear_solves;
  ++stats.factorizations;
  if (!cholesky_.factorize(A_definite_.matrix())) {
    stats.message = fmt::format(
        "Newton iteration {}: M - {:g} D - {:g} K_definite is not positive definite (column {})",
        it, s, s * s, cholesky_.failed_column());
    return StepStatus::linear_solve_failed;
  }
  b_v_ = (mass_.array() > 0.0).select(-(s * s) * grad_, 0.0);
  cholesky_.solve(b_v_, dw_);
  dw_ = (mass_.array() > 0.0).select(dw_, 0.0);
  return StepStatus::ok;
}

void StageNewton::state_of_stage(CRef x, CRef v, double s, double theta, CRef w, Vec& z) const {
  const Eigen::Index n = x.size();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(mass_[i] > 0.0)) continue;  // fixed: z keeps x and v there
    const double v_u = (w[i] - x[i]) / s;
    z[i] = x[i] + (w[i] - x[i]) / theta;
    z[n + i] = v[i] + (v_u - v[i]) / theta;
  }
}

double StageNewton::residual(const Problem& p, double ts, double h, double theta, const Vec& y,
                             const Vec& z) {
  u_ = y + theta * (z - y);  // stage value u = y + theta (z - y)
  p.rhs(ts, u_, fu_);
  g_ = z - y - h * fu_;  // G(z) = z - y - h f(ts, u)
  return split_ ? scaled_squared_norm(g_, theta * h) : g_.squaredNorm();
}

StepStatus StageNewton::solve(const Problem& p, double t, double h, double theta, const Vec& y,
                              Vec& z, StepStats& stats) {
  constexpr double kArmijo = 1e-4;    // c: the decrease demanded, a fraction of the linear one
  constexpr double kAlphaMin = 1e-8;  // below this the line search has stalled
  // Deuflhard's restricted monotonicity test at the full step, 1 - lambda / 4 at lambda = 1
  constexpr double kContraction = 0.75;
  const double ts = t + theta * h;
  // z holds the predictor on entry (ThetaMethod::step)
  double phi = residual(p, ts, h, theta, y, z);  // |S G(z)|^2 (twice the merit)
  for (long it = 1; it <= max_iterations_; ++it) {
    StepStatus solved = StepStatus::ok;
    if (velocity_block_) {
      solved = solve_velocity_block(*p.mechanical(), ts, theta * h, it, stats);
    } else {
      jacobian(p, ts, u_);
      solved = solve_full(theta, h, it, stats);
    }
    if (solved != StepStatus::ok) return solved;
    ++stats.newton_iterations;
    const double step = dz_.lpNorm<Eigen::Infinity>();
    stats.last_residual = step;
    if (!std::isfinite(step)) {
      stats.message = fmt::format("Newton iteration {} produced a non-finite update", it);
      return StepStatus::nonlinear_solve_failed;
    }
    trial_ = z + dz_;
    if (step <= tol_ * (1.0 + trial_.lpNorm<Eigen::Infinity>())) {
      z = trial_;
      return StepStatus::ok;
    }
    if (potential_) {
      // The full Newton step if it descends E by Armijo's fraction, else the definite
      // direction, backtracked on E; both on the E of this iterate (D frozen at u).
      const MechanicalSystem& m = *p.mechanical();
      const Eigen::Index n = m.dofs();
      const auto x = y.head(n);
      const auto v = y.tail(n);
      const double s = theta * h;
      w_ = u_.head(n);
      potential_gradient(x, v, s);
      double noise = 0.0;  // E's rounding error: a decrease below it cannot be seen
      const double e_0 = incremental_potential(m, x, v, s, w_, &noise);
      w_trial_ = x + theta * (trial_.head(n) - x);  // the stage position of z + dz
      dw_ = w_trial_ - w_;
      double slope = grad_.dot(dw_);
      const double e_full = incremental_potential(m, x, v, s, w_trial_);
      bool take = slope < 0.0 && (-slope <= noise || e_full <= e_0 + kArmijo * slope);
      double contraction = std::numeric_limits<double>::quiet_NaN();
      const double residual_inf = g_.lpNorm<Eigen::Infinity>();  // |G(z)|_inf, for the trace
      if (!take && e_full <= e_0 + noise) {
        // E does not rise (to its rounding) though the step is no Armijo descent: take it if
        // Newton contracts there, |simplified step| <= kContraction |dz| (the simplified step
        // from this iterate's factorization and the trial's residual, which is the next
        // iteration's if taken).
        const double dz_squared = scaled_squared_norm(dz_, s);
        phi = residual(p, ts, h, theta, y, trial_);
        velocity_block_step(s, simplified_);
        contraction = std::sqrt(scaled_squared_norm(simplified_, s) / dz_squared);
        take = contraction <= kContraction;                // NaN: not taken
        if (!take) phi = residual(p, ts, h, theta, y, z);  // u_, f(u_), g_ at z again
      }
      if (take) {
        if (trace_)
          trace_({it, &z, &trial_, step, residual_inf, e_0, e_full, true, 0.0, contraction});
        if (std::isnan(contraction)) phi = residual(p, ts, h, theta, y, trial_);
        z = trial_;
        continue;
      }
      ++stats.line_search_backtracks;  // the full Newton step rejected
      const StepStatus definite = definite_direction(m, ts, s, it, stats);
      if (definite != StepStatus::ok) return definite;
      slope = grad_.dot(dw_);  // -s^2 grad^T A^-1 grad < 0
      double alpha = 1.0;
      double e_alpha = e_0;
      for (;;) {
        w_trial_ = w_ + alpha * dw_;
        if (-slope <= noise) break;  // a decrease E cannot resolve: the full step
        const double e = incremental_potential(m, x, v, s, w_trial_);
        e_alpha = e;
        if (e <= e_0 + kArmijo * alpha * slope) break;  // NaN: cut
        ++stats.line_search_backtracks;
        // The minimizer of the quadratic through E(0), E'(0) = slope and E(alpha), in
        // [alpha / 10, alpha / 2]; a non-finite trial takes the smallest cut.
        const double curvature = e - e_0 - slope * alpha;
        const double minimizer =
            std::isfinite(e) ? -slope * alpha * alpha / (2.0 * curvature) : 0.0;
        alpha = std::clamp(minimizer, 0.1 * alpha, 0.5 * alpha);
        if (alpha < kAlphaMin) {
          stats.message = fmt::format(
              "Newton iteration {}: the line search on the incremental potential stalled "
              "(step length below {:g}): |G(z)|_inf = {:.3e}, |dz|_inf = {:.3e} exceeds "
              "newton_tol (1 + |z|_inf) = {:.3e}",
              it, kAlphaMin, g_.lpNorm<Eigen::Infinity>(), step,
              tol_ * (1.0 + z.lpNorm<Eigen::Infinity>()));
          return StepStatus::nonlinear_solve_failed;
        }
      }
      // The full step accepted: E may fall further along dw, since the clamped Hessian
      // overestimates the curvature where compressed springs make E's own negative; double
      // alpha while E decreases and Armijo holds (only potential evaluations).
      constexpr int kMaxExpansions = 30;
      bool expanding = alpha == 1.0 && -slope > noise;
      for (int j = 0; expanding && j < kMaxExpansions; ++j) {
        w_probe_ = w_ + (2.0 * alpha) * dw_;
        const double e = incremental_potential(m, x, v, s, w_probe_);
        expanding = e < e_alpha && e <= e_0 + kArmijo * 2.0 * alpha * slope;
        if (expanding) {
          alpha *= 2.0;
          e_alpha = e;
          w_trial_ = w_probe_;
        }
      }
      trial_ = z;
      state_of_stage(x, v, s, theta, w_trial_, trial_);
      if (trace_)
        trace_({it, &z, &trial_, step, residual_inf, e_0, e_alpha, false, alpha,
                std::numeric_limits<double>::quiet_NaN()});
      z = trial_;
      phi = residual(p, ts, h, theta, y, z);
      continue;
    }
    // Backtracking from the full step until phi decreases sufficiently (plain Newton: the
    // full step); the trial's residual is the next iteration's.
    double alpha = 1.0;
    double phi_trial = residual(p, ts, h, theta, y, trial_);
    while (line_search_ && !(phi_trial <= (1.0 - 2.0 * kArmijo * alpha) * phi)) {  // NaN: cut
      ++stats.line_search_backtracks;
      // The minimizer of the quadratic q(a) with q(0) = phi, q'(0) = -2 phi, q(alpha) =
      // phi_trial, in [alpha / 10, alpha / 2]; a non-finite trial takes the smallest cut.
      const double curvature = phi_trial - phi + 2.0 * phi * alpha;
      const double minimizer = std::isfinite(phi_trial) ? phi * alpha * alpha / curvature : 0.0;
      alpha = std::clamp(minimizer, 0.1 * alpha, 0.5 * alpha);
      if (alpha < kAlphaMin) {
        residual(p, ts, h, theta, y, z);  // g_ at z again, for the message
        stats.message = fmt::format(
            "Newton iteration {}: the line search stalled (step length below {:g}): |G(z)|_inf "
            "= {:.3e}, |dz|_inf = {:.3e} exceeds newton_tol (1 + |z|_inf) = {:.3e}",
            it, kAlphaMin, g_.lpNorm<Eigen::Infinity>(), step,
            tol_ * (1.0 + z.lpNorm<Eigen::Infinity>()));
        return StepStatus::nonlinear_solve_failed;
      }
      trial_ = z + alpha * dz_;
      phi_trial = residual(p, ts, h, theta, y, trial_);
    }
    phi = phi_trial;
    z = trial_;
  }
  stats.message = fmt::format(
      "Newton did not converge in {} iterations: the last update |dz|_inf = {:.3e} exceeds "
      "newton_tol (1 + |z|_inf) = {:.3e}; the residual there |G(z)|_inf = {:.3e}",
      max_iterations_, stats.last_residual, tol_ * (1.0 + z.lpNorm<Eigen::Infinity>()),
      g_.lpNorm<Eigen::Infinity>());
  return StepStatus::nonlinear_solve_failed;
}

ThetaMethod::ThetaMethod(const MethodInfo& info, double theta, const Parameters& options)
    : info_(info),
      theta_(theta),
      newton_(options),
      extrapolate_(options.choice("newton_predictor") == "extrapolate") {}

void ThetaMethod::init(const Problem& p, double /*t0*/, const Vec& y0) {
  newton_.init(p, y0.size());
  z_.resize(y0.size());
  y_previous_.resize(y0.size());
  h_previous_ = 0.0;  // no step taken yet
}

StepStatus ThetaMethod::step(const Problem& p, double t, double h, Vec& y, StepStats& stats) {
  // Linear extrapolation through the last two states, else the old state.
  if (extrapolate_ && h_previous_ > 0.0) {
    z_ = y + (h / h_previous_) * (y - y_previous_);
  } else {
    z_ = y;
  }
  const StepStatus s = newton_.solve(p, t, h, theta_, y, z_, stats);
  if (s == StepStatus::ok) {
    y_previous_ = y;
    h_previous_ = h;
    y = z_;
  }
  return s;
}

}  // namespace odestudy
