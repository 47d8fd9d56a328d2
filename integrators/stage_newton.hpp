// Newton's method for the stage equation of the one-stage implicit methods,
//
//   G(z) = z - y - h f(t + theta h, y + theta (z - y)) = 0,   z = y_{k+1}
//
// theta = 1 gives implicit Euler, theta = 1/2 the implicit midpoint rule. Each iteration
// solves (I - theta h J(u)) dz = -G(z) with J = df/dy at the current stage value u (full
// Newton: quadratic convergence), J analytic where the problem has one and forward
// differences otherwise, and an LU factorization: dense (partial pivoting) up to 64 unknowns,
// else sparse (Eigen::SparseLU) with its symbolic analysis done once per sparsity pattern.
// Converged when |dz|_inf <= tol (1 + |z|_inf), dz the full Newton step.
//
// Globalization (newton_line_search). `auto` (the default) is `potential` on problems that
// have a potential (MechanicalSystem::potential: the spring networks, cloth and soft body
// without body contact) and `none` on the others (the rotating field, the exponential decay,
// the damped spring, jacobian=finite-difference, newton_system=full, soft bodies in contact:
// today's plain Newton); `potential` asked for where it cannot run is refused.
//
// potential: descent on the incremental potential. With s = theta h, u = [w; v_u] the stage
// value and G = [g_x; g_v], g_x = 0 gives v_u = (w - x) / s, and g_v = 0 then reads
//
//   M (w - x - s v) / s^2 = f(w, (w - x) / s):
//
// the stage equation of both methods is an implicit Euler step of length s for w. For a force
// f(x, v) = -grad U(x) + D(x) v (D = df/dv symmetric, negative semi-definite: the dampers
// along the springs, the drag of a held particle) and D frozen at the iterate's w_k,
//
//   E_k(w) = |w - x - s v|_M^2 / (2 s^2) + U(w) - (w - x)^T D(w_k) (w - x) / (2 s)
//
// has grad E_k(w_k) = M (w_k - x - s v) / s^2 - f(w_k, (w_k - x) / s), the stage equation's
// residual at w_k (exactly: f is linear in v), and, at an iterate with g_x = 0,
// M g_v = h grad E_k. Its Hessian (M - s D - s^2 K_spring) / s^2 is indefinite where springs
// are compressed; H = (M - s D - s^2 K_definite) / s^2 with the compressed springs' transverse
// terms clamped (Stiffness::spring_definite) is symmetric positive definite, so
// dw = -H^-1 grad E_k = -s^2 A^-1 grad E_k (A = M - s D - s^2 K_definite, CHOLMOD's Cholesky,
// sparse_cholesky.hpp) descends E_k: grad E_k . dw = -s^2 grad^T A^-1 grad < 0. Each iteration:
//   1. the full Newton step dz of the true G (the velocity block with the exact K, as plain
//      Newton) and today's stopping test on it, unchanged: converged when |dz|_inf <= tol
//      (1 + |z|_inf), so the result is a root of the actual stage equation, not of the
//      modified one;
//   2. that step is taken if it descends E_k by Armijo's fraction, E_k(w + dw_N) <= E_k(w) +
//      c grad E_k . dw_N with grad E_k . dw_N < 0 (dw_N = theta dx_N): where every full step
//      passes, the iterates are plain Newton's bit for bit; a descent step whose predicted
//      decrease -grad E_k . dw_N is below E's rounding error (dofs x eps x the magnitude of
//      its terms: near the root, where E cannot see the step) is taken as well. Else, if it
//      does not raise E_k beyond that rounding error, it is taken when Newton contracts
//      there: the simplified Newton step dz_s = -(dG/dz(z))^-1 G(z + dz) (this iterate's
//      factorization, one more back-substitution) has |S dz_s|_2 <= 3/4 |S dz|_2, S as for
//      armijo below (P. Deuflhard, "Newton Methods for Nonlinear Problems", Springer 2004,
//      sec. 3.3: the restricted monotonicity test 1 - lambda / 4 at lambda = 1; affine
//      invariant, so blind neither to E's rounding nor to the scaling of G). Needed near a
//      root where E_k is not convex along the step (buckling) or the dampers' position
//      terms make dG/dz unsymmetric: there the full step can rise E_k's linear model by a
//      few rounding errors, E cannot judge the rest, and the definite direction, whose
//      matrix is not dG/dz, crept away from the root (measured: step 18 of the n = 64 cloth
//      at h = 1/60 failed at 100 iterations; from iteration 16 on, where plain Newton
//      converges in 6, all 85 took the definite direction, the first 30 below E's rounding
//      error; with the test it converges in 22, README, "Newton systems"). A rejected test
//      costs two right-hand sides (the trial's and the iterate's again);
//   3. otherwise (one backtrack counted) the direction dw above (one Cholesky factorization,
//      counted in `factorizations`), backtracked from alpha = 1 until E_k(w + alpha dw) <=
//      E_k(w) + c alpha grad E_k . dw (quadratic interpolation in [alpha/10, alpha/2], each
//      rejection a backtrack; a failure below alpha = 1e-8; alpha = 1 when the predicted
//      decrease is below E's rounding error), and the new iterate is the state
//      whose stage position is w + alpha dw and whose g_x is 0 (v_u = (w - x) / s; fixed DOFs
//      keep theirs).
// E_k is re-frozen at every iterate, so without dampers the accepted iterates decrease one
// function E (a step taken by the contraction test: do not raise it beyond its rounding);
// with them each does so for the E of its iterate. U is the problem's potential
// (springs, anchors, gravity, penalty contact), evaluated with neither a force nor a counted
// right-hand side; a rejected trial costs one potential evaluation, an accepted one the next
// iteration's residual as before; a doubling after an accepted full step (below) one each.
// c = 1e-4 as below. Where the definite direction's full step is accepted, alpha doubles
// while E_k keeps falling and Armijo holds: the clamped Hessian overestimates E's curvature
// along the buckling modes (where E's own is negative), and without the doubling the
// iteration crept out of such a saddle in steps of |dw| ~ 1e-6. Measured on the n = 32 cloth
// at h = 1/60 (README, "Newton systems"): plain Newton fails at step 26 (implicit-euler) and
// 12 (implicit-midpoint), the Armijo line search on |S G|^2 stalls at steps 26 and 29; this
// runs all 60 steps of both, in at most 30 and 63 iterations a step (hence newton_max = 100).
//
// armijo: a backtracking line search (Armijo) on the merit function
//
//   phi(z) = 1/2 |S G(z)|_2^2,   S = diag(I / (theta h), I) on y = [x; v], else S = I,
//
// which puts both halves of G in velocity units (g_x is the position the step misses, about
// theta h times a velocity: dx = -g_x + theta h dv below). For the Newton step dz,
// grad phi . dz = -(S G)^T S dG/dz (dG/dz)^-1 G = -2 phi for any fixed S, so dz descends phi
// wherever dG/dz is regular, and z + alpha dz is accepted at the first alpha = 1, alpha_2,
// ... with phi(z + alpha dz) <= (1 - 2 c alpha) phi(z), c = 1e-4; alpha_{j+1} minimizes the
// quadratic through phi(0), phi'(0) = -2 phi(0) and phi(alpha_j), kept in
// [alpha_j / 10, alpha_j / 2] (J. E. Dennis, R. B. Schnabel, "Numerical Methods for
// Unconstrained Optimization and Nonlinear Equations", SIAM 1996, sec. 6.3; C. T. Kelley,
// "Solving Nonlinear Equations with Newton's Method", SIAM 2003, sec. 1.11). It works on any
// problem (no potential needed). A step that passes the stopping test is taken whole without
// the line search, and where the full steps pass Armijo the iterates are those of plain
// Newton bit for bit (the trial's residual is the next iteration's, so no extra right-hand
// sides); the solution is the same root to the same test. The step fails when alpha falls
// below 1e-8 (the line search stalled: a local minimum of phi or round-off) or after
// newton_max iterations. none takes every full step: plain Newton. Measured, the merit
// line search does not pay on the cloth: on a stiff n = 6 cloth at h = 0.05 to 0.2 it fails
// in 20 iterations where plain Newton converges in 8 to 13 (the iterates' |G| is not
// monotone on the way to the root, and the monotone merit forbids the steps that get there),
// on the n = 32 cloth at h = 1/60 it stalls at a local minimum of phi that is no root, where
// dG/dz is nearly singular (the compressed springs make M - theta^2 h^2 K indefinite);
// README, "Newton systems".
//
// Predictor (newton_predictor): old-state z = y, whose first Newton step is the linearized
// step baraff-witkin takes; extrapolate z = y_k + (h / h_{k-1}) (y_k - y_{k-1}) through the
// last two accepted states (the first step takes z = y), O(h^2) from a smooth solution's root
// instead of O(h). Measured on the n = 32 cloth at h = 1/60 (steps 2 to 24) it cuts
// implicit-euler's Newton iterations a step from 10.3 to 6.7 and raises implicit-midpoint's
// from 11.8 to 13.7 (its stiff modes are not damped, so the last increment is a poor guess
// of the next), hence not the default (README, "Newton systems").
//
// Mechanical problems (y = [x; v], f = [v; M^-1 f(t, x, v)], M diagonal) solve the same
// Newton system through its velocity block (option newton_system=auto; full: the 2n system
// above). With K = df/dx and D = df/dv exact at u, G = [g_x; g_v] and dz = [dx; dv],
//
//   dG/dz = [[I, -theta h I], [-theta h M^-1 K, I - theta h M^-1 D]],
//
// the first row gives dx = -g_x + theta h dv, and the second, with dx inserted and
// multiplied by M,
//
//   (M - theta h D - theta^2 h^2 K) dv = -M g_v - theta h K g_x.
//
// The same Newton iterates up to round-off (so the same iteration counts) from an LU of
// half the unknowns and a quarter of the matrix; K is not symmetric (the dampers' position
// terms), so an LU and not a Cholesky factorization: dense up to 64 DOFs, else UMFPACK's
// (T. A. Davis, "Algorithm 832: UMFPACK V4.3", ACM TOMS 30(2), 2004) with its symbolic
// analysis once per pattern; on the cloth's block it factorized 2 to 5 times faster than
// Eigen::SparseLU and KLU (README, "Newton systems"). The matrix is ImplicitSystemMatrix's
// (linearized_implicit.hpp) filled with h -> theta h: fixed DOFs (inverse mass 0) have
// identity rows and columns and right-hand side -g_v, which is exactly 0 there (the
// predictor z = y starts with g_v = 0 and M^-1 f = 0 keeps it so), so the dropped column
// terms (M - theta h D - theta^2 h^2 K)_{free, fixed} dv_fixed are exactly 0 too; their
// positions still move with dx = -g_x + theta h dv.
#pragma once

#include <Eigen/LU>
#include <Eigen/SparseLU>

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "odestudy/integrators/integrator.hpp"
#include "odestudy/integrators/linearized_implicit.hpp"
#include "odestudy/integrators/sparse_cholesky.hpp"

namespace odestudy {

// One iteration of StageNewton::solve that takes a step (newton_line_search=potential/auto),
// for diagnosis and tests; the states are valid during the call only.
struct NewtonIterate {
  long iteration = 0;
  const Vec* state = nullptr;  // z_k
  const Vec* next = nullptr;   // z_{k+1}
  double update = 0.0;         // |dz|_inf of the full Newton step of the true G at z_k
  double residual = 0.0;       // |G(z_k)|_inf
  double merit = 0.0;          // E_k(w_k)
  double merit_next = 0.0;     // E_k(w_{k+1})
  bool full_step = false;      // the full Newton step taken
  double alpha = 0.0;          // the definite direction's step length (0: the full Newton step)
  // |S simplified step|_2 / |S dz|_2 where the contraction test was made, else NaN
  double contraction = 0.0;
};

class StageNewton {
 public:
  static std::vector<ParameterSpec> options();
  explicit StageNewton(const Parameters& options);
  ~StageNewton();
  StageNewton(const StageNewton&) = delete;
  StageNewton& operator=(const StageNewton&) = delete;

  void init(const Problem& p, Eigen::Index n);
  // Why newton_line_search=potential cannot run on p (no potential, no velocity block).
  std::optional<std::string> not_applicable(const Problem& p) const;
  // z: the predictor on entry, the solution on success.
  [[nodiscard]] StepStatus solve(const Problem& p, double t, double h, double theta, const Vec& y,
                                 Vec& z, StepStats& stats);
  // Called after every iteration of the potential descent that takes a step.
  void set_trace(std::function<void(const NewtonIterate&)> trace) { trace_ = std::move(trace); }

 private:
  void jacobian(const Problem& p, double t, const Vec& u);  // J_ = df/dy(t, u)
  // u_, fu_, g_ at the iterate z; returns |S G(z)|_2^2.
  double residual(const Problem& p, double ts, double h, double theta, const Vec& y, const Vec& z);
  // dz_ = -(dG/dz)^-1 g_ by the 2n system (dense or sparse LU) or the velocity block.
  [[nodiscard]] StepStatus solve_full(double theta, double h, long it, StepStats& stats);
  [[nodiscard]] StepStatus solve_velocity_block(const MechanicalSystem& m, double ts,
                                                double theta_h, long it, StepStats& stats);
  // dz = the Newton step for the residual g_ from the block's current factorization.
  void velocity_block_step(double theta_h, Vec& dz);
  // |S dz|_2^2 with S = diag(I / (theta h), I) on dz = [dx; dv]: both halves in velocity units.
  static double scaled_squared_norm(const Vec& dz, double theta_h);
  // The factorization of the velocity block A_v_ (dense or sparse).
  [[nodiscard]] bool factorize_velocity_block();

  // The incremental potential (newton_line_search=potential/auto, see above). At the stage
  // value u_ = [w; v_u] of the iterate, with D_ (at w) frozen and s = theta h:
  //   E(w') = |w' - x - s v|_M^2 / (2 s^2) + U(w') - (w' - x)^T D (w' - x) / (2 s).
  // noise (if given): a bound on E's rounding error.
  double incremental_potential(const MechanicalSystem& m, CRef x, CRef v, double s, CRef w,
                               double* noise = nullptr);
  // grad_ = grad E(w) at the iterate, 0 on fixed DOFs (from fu_, u_ and D_).
  void potential_gradient(CRef x, CRef v, double s);
  // dw_ = -s^2 (M - s D - s^2 K_definite)^-1 grad_, the descent direction (CHOLMOD).
  [[nodiscard]] StepStatus definite_direction(const MechanicalSystem& m, double ts, double s,
                                              long it, StepStats& stats);
  // The state z whose stage position is w and whose first half of G is 0:
  // v_u = (w - x) / s, z = y + (u - y) / theta on free DOFs (fixed DOFs keep z's values).
  void state_of_stage(CRef x, CRef v, double s, double theta, CRef w, Vec& z) const;

  double tol_;
  long max_iterations_;
  bool finite_differences_;
  bool full_system_;  // newton_system=full
  bool line_search_;  // newton_line_search=armijo
  // newton_line_search=potential, or auto; resolved by init(): the problem has a potential
  // and the velocity block is solved.
  enum class Globalization { automatic, potential, merit, none };
  Globalization globalization_;
  bool potential_ = false;  // the incremental potential's descent, resolved
  SpMat J_, A_, identity_;
  Eigen::SparseLU<SpMat> lu_;
  static constexpr Eigen::Index kDenseLimit = 64;  // dense LU up to this many unknowns
  bool dense_ = false;
  Eigen::MatrixXd dense_A_;
  Eigen::PartialPivLU<Eigen::MatrixXd> dense_lu_;
  bool analyzed_ = false;
  Eigen::Index pattern_nnz_ = -1;
  Vec u_, fu_, g_, dz_, fd_u_, fd_f_;
  Vec trial_;           // z + alpha dz
  bool split_ = false;  // y = [x; v]: S scales the position half of G by 1 / (theta h)
  Eigen::MatrixXd fd_dense_;
  // The velocity block (mechanical problems): K, D at u, the matrix M - theta h D -
  // theta^2 h^2 K and its right-hand side; n dofs.
  bool velocity_block_ = false;
  SpMat K_, D_;
  ImplicitSystemMatrix A_v_;
  struct SparseLuOfBlock;  // UMFPACK, kept out of this header
  std::unique_ptr<SparseLuOfBlock> block_lu_;
  Vec mass_, b_v_, k_g_;
  // The incremental potential: K_definite at u, the Cholesky factor of M - s D - s^2
  // K_definite (on A_v_'s pattern), the stage positions and the gradient.
  SpMat K_definite_;
  ImplicitSystemMatrix A_definite_;
  SparseCholesky cholesky_;
  Vec w_, grad_, dw_, w_trial_, w_probe_, d_w_;
  Vec simplified_;
  std::function<void(const NewtonIterate&)> trace_;
};

// A one-stage implicit method y_{k+1} = z with G(z) = 0 for a fixed theta.
class ThetaMethod final : public Integrator {
 public:
  ThetaMethod(const MethodInfo& info, double theta, const Parameters& options);
  const MethodInfo& info() const override { return info_; }
  std::optional<std::string> not_applicable(const Problem& p) const override {
    return newton_.not_applicable(p);
  }
  void init(const Problem& p, double t0, const Vec& y0) override;
  StepStatus step(const Problem& p, double t, double h, Vec& y, StepStats& stats) override;

 private:
  const MethodInfo& info_;
  double theta_;
  StageNewton newton_;
  bool extrapolate_;  // newton_predictor=extrapolate
  Vec z_, y_previous_;
  double h_previous_ = 0.0;
};

}  // namespace odestudy
