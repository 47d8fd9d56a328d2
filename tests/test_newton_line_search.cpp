// The Newton methods' globalization (integrators/stage_newton.hpp): a backtracking line search
// on phi(z) = 1/2 |S G(z)|^2, S = diag(I / (theta h), I) on y = [x; v].
//
// Measured here: on a stiff small cloth at a large step the full Newton step increases phi
// and the accepted iterates of the line search decrease it strictly; where the line search
// converges with backtracks, the accepted iterate satisfies the stage equation
// G(z) = z - y - h f(t + theta h, y + theta (z - y)) = 0 within the bound the stopping test
// gives, |G(z)|_inf <= |dG/dz|_inf tol (1 + |z|_inf) (the last update dz bounds the error
// z - z* once Newton converges quadratically, and G(z) = dG/dz (z - z*) to first order), and
// the 2n system takes the same steps; the counters count: each rejected trial is one
// right-hand side, so on a converged step with the analytic Jacobian the evaluations are 1
// (at z = y) + the iterations before the last (each accepted trial) + the backtracks. On a
// mild problem no trial is rejected and the iterates are plain Newton's bit for bit. The
// extrapolating predictor (newton_predictor=extrapolate) is measured on the damped spring.
#include <gtest/gtest.h>

#include "newton_runs.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/stage_newton.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

constexpr double kTol = 1e-10;

Parameters newton_options(const std::string& line_search, long max_iterations = 20) {
  return stage_newton_options(line_search, kTol, max_iterations);
}

// |S G(z)|^2 and |G(z)|_inf, from the problem's right-hand side.
struct Residual {
  double scaled_squared;
  double inf;
};
Residual stage_residual(const Problem& p, double t, double h, double theta, const Vec& y,
                        const Vec& z) {
  const Vec u = y + theta * (z - y);
  Vec f(y.size());
  p.rhs(t + theta * h, u, f);
  const Vec g = z - y - h * f;
  const Eigen::Index n = g.size() / 2;
  return {g.head(n).squaredNorm() / (theta * h * theta * h) + g.tail(n).squaredNorm(),
          g.lpNorm<Eigen::Infinity>()};
}

// |I - theta h J(u)|_inf at the stage value of z.
double newton_matrix_norm(const Problem& p, double t, double h, double theta, const Vec& y,
                          const Vec& z) {
  SpMat J;
  EXPECT_TRUE(p.jacobian(t + theta * h, y + theta * (z - y), J));
  SpMat identity(J.rows(), J.cols());
  identity.setIdentity();
  const SpMat A = identity - theta * h * J;
  double norm = 0.0;
  for (Eigen::Index row = 0; row < A.rows(); ++row)
    norm = std::max(norm, A.row(row).cwiseAbs().sum());
  return norm;
}

struct Solve {
  StepStatus status;
  Vec z;
  StepStats stats;
  long rhs_evals;
};
Solve solve_stage(const Problem& p, double h, double theta, const std::string& line_search,
                  long max_iterations = 20, const std::string& system = "auto") {
  Parameters o = newton_options(line_search, max_iterations);
  o.set("newton_system", system);
  StageNewton newton(o);
  const Vec y = p.initial_state();
  newton.init(p, y.size());
  Solve s{StepStatus::ok, y, {}, 0};  // the predictor z = y
  const long before = p.counters().rhs;
  s.status = newton.solve(p, 0.0, h, theta, y, s.z, s.stats);
  s.rhs_evals = p.counters().rhs - before;
  return s;
}

// A stiff small cloth: 6 x 6 particles, stiff structural springs, dampers, two corners
// pinned.
std::unique_ptr<Problem> stiff_cloth() {
  return make_problem("cloth", {"n=6", "ks_structural=1e5", "kd=2", "pinned=corners"});
}
constexpr double kLargeStep = 0.2;

// Where the line search converges with backtracks (implicit midpoint, h = 0.05): the accepted
// iterate satisfies the stage equation within the bound the stopping test gives, and the
// counters add up. (Plain Newton converges here too, in fewer iterations: the measured price
// of the monotone merit, README "Newton systems".)
TEST(NewtonLineSearch, ConvergesWithBacktracksToTheStoppingBound) {
  auto cloth = stiff_cloth();
  const Vec y = cloth->initial_state();
  const double h = 0.05, theta = 0.5;
  const Solve armijo = solve_stage(*cloth, h, theta, "armijo");
  ASSERT_EQ(armijo.status, StepStatus::ok) << armijo.stats.message;
  EXPECT_GT(armijo.stats.line_search_backtracks, 0);
  // The same stopping test: the last update passed it.
  EXPECT_LE(armijo.stats.last_residual, kTol * (1.0 + armijo.z.lpNorm<Eigen::Infinity>()));
  // The accepted iterate satisfies the stage equation to the stopping tolerance.
  const Residual r = stage_residual(*cloth, 0.0, h, theta, y, armijo.z);
  const double bound = newton_matrix_norm(*cloth, 0.0, h, theta, y, armijo.z) * kTol *
                       (1.0 + armijo.z.lpNorm<Eigen::Infinity>());
  EXPECT_LE(r.inf, bound);
  // The step did something: z moved from the predictor by far more than the stopping bound.
  EXPECT_GT((armijo.z - y).lpNorm<Eigen::Infinity>(),
            1e6 * kTol * (1.0 + armijo.z.lpNorm<Eigen::Infinity>()));
  // Counters: one right-hand side at z = y, one for each accepted trial before the last
  // iteration (whose step passed the test and was taken unevaluated), one per backtrack.
  EXPECT_EQ(armijo.rhs_evals,
            1 + (armijo.stats.newton_iterations - 1) + armijo.stats.line_search_backtracks);
  // The same globalized iterates through the 2n system: the same counts.
  const Solve full = solve_stage(*cloth, h, theta, "armijo", 20, "full");
  ASSERT_EQ(full.status, StepStatus::ok) << full.stats.message;
  EXPECT_EQ(armijo.stats.newton_iterations, full.stats.newton_iterations);
  EXPECT_EQ(armijo.stats.line_search_backtracks, full.stats.line_search_backtracks);
}

// On the stiff cloth at h = 0.2 the full Newton step from z = y increases phi, and the line
// search's accepted iterates decrease it strictly (Armijo: phi_{k+1} <= (1 - 2 c alpha)
// phi_k); the k-th iterate is what a solve capped at k iterations leaves in z. Neither
// converges there in 20 iterations (README, "Newton systems"); on a failure at the cap every
// iteration's accepted trial was evaluated: 1 + iterations + backtracks right-hand sides.
TEST(NewtonLineSearch, MeritDecreasesWhereTheFullStepIncreasesIt) {
  auto cloth = stiff_cloth();
  const Vec y = cloth->initial_state();
  for (const double theta : {1.0, 0.5}) {
    const double phi_0 = stage_residual(*cloth, 0.0, kLargeStep, theta, y, y).scaled_squared;
    const Solve plain = solve_stage(*cloth, kLargeStep, theta, "none", 1);
    EXPECT_EQ(plain.stats.line_search_backtracks, 0) << theta;
    EXPECT_GT(stage_residual(*cloth, 0.0, kLargeStep, theta, y, plain.z).scaled_squared, phi_0)
        << theta;
    double phi = phi_0;
    for (long k = 1; k <= 10; ++k) {
      const Solve capped = solve_stage(*cloth, kLargeStep, theta, "armijo", k);
      ASSERT_EQ(capped.status, StepStatus::nonlinear_solve_failed) << theta << " " << k;
      EXPECT_EQ(capped.rhs_evals, 1 + k + capped.stats.line_search_backtracks) << theta;
      const double phi_k =
          stage_residual(*cloth, 0.0, kLargeStep, theta, y, capped.z).scaled_squared;
      EXPECT_LT(phi_k, phi) << "theta " << theta << " iterate " << k;
      phi = phi_k;
    }
  }
}

// A mild problem (the pinned, damped n = 6 cloth at h = 1/240): every full step passes
// Armijo, no backtracks, and the steps are plain Newton's bit for bit. (At h = 1/60 the line
// search backtracks 10 times in 10 implicit-euler steps and costs 59 Newton iterations where
// plain Newton takes 52.)
TEST(NewtonLineSearch, NoBacktracksAndPlainNewtonsStepsOnMildCloth) {
  auto cloth = make_problem("cloth", {"n=6", "kd=2", "pinned=corners"});
  const double h = 1.0 / 240.0;
  for (const std::string method : {"implicit-euler", "implicit-midpoint"}) {
    std::vector<Vec> states[2];
    long newton[2] = {0, 0};
    long backtracks[2] = {0, 0};
    const std::string searches[2] = {"armijo", "none"};
    for (int i = 0; i < 2; ++i) {
      Parameters o(find_integrator(method)->options);
      o.set("newton_line_search", searches[i]);
      const NewtonRun r = run_newton_steps(*cloth, method, o, h, 10);
      ASSERT_EQ(r.states.size(), 10U) << method << " " << searches[i];
      for (const long it : r.iterations) newton[i] += it;
      backtracks[i] = r.backtracks;
      states[i] = r.states;
    }
    EXPECT_EQ(backtracks[0], 0) << method;
    EXPECT_EQ(backtracks[1], 0) << method;
    EXPECT_EQ(newton[0], newton[1]) << method;
    EXPECT_GT(newton[0], 10) << method;  // more than one iteration a step: Newton iterated
    for (std::size_t k = 0; k < states[0].size(); ++k)
      EXPECT_EQ(states[0][k], states[1][k]) << method << " step " << k;
  }
}

NewtonRun run_with_predictor(const Problem& p, const std::string& method,
                             const std::string& predictor, double h, long steps) {
  Parameters o(find_integrator(method)->options);
  o.set("newton_predictor", predictor);
  o.set_value("newton_tol", kTol);
  return run_newton_steps(p, method, o, h, steps);
}

// newton_predictor=extrapolate on the damped spring (smooth): the first step has no previous
// state and is the old-state predictor's bit for bit; afterwards the extrapolated start is
// O(h^2) from the root instead of O(h), so Newton needs fewer iterations, and both end at
// the same root: after one step's convergence |dz| <= tol (1 + |z|), the two iterates differ
// by at most the two stopping bounds (Newton's last update bounds its error once it
// converges quadratically), and the errors carry through the contractive steps.
TEST(NewtonPredictor, ExtrapolationSavesIterationsAndFindsTheSameSteps) {
  auto spring = make_problem("damped-spring");
  const double h = 0.05;
  const long steps = 40;
  for (const std::string method : {"implicit-euler", "implicit-midpoint"}) {
    const NewtonRun old_state = run_with_predictor(*spring, method, "old-state", h, steps);
    const NewtonRun extrapolated = run_with_predictor(*spring, method, "extrapolate", h, steps);
    ASSERT_EQ(old_state.states.size(), extrapolated.states.size());
    EXPECT_EQ(old_state.states[0], extrapolated.states[0]) << method;
    EXPECT_EQ(old_state.iterations[0], extrapolated.iterations[0]) << method;
    long sum_old = 0, sum_extrapolated = 0;
    for (long k = 1; k < steps; ++k) {
      sum_old += old_state.iterations[k];
      sum_extrapolated += extrapolated.iterations[k];
    }
    EXPECT_LT(sum_extrapolated, sum_old) << method;
    for (long k = 0; k < steps; ++k) {
      const Vec& a = old_state.states[k];
      const double bound =
          2.0 * static_cast<double>(k + 1) * kTol * (1.0 + a.lpNorm<Eigen::Infinity>());
      EXPECT_LE((a - extrapolated.states[k]).lpNorm<Eigen::Infinity>(), bound)
          << method << " step " << k;
    }
  }
}

}  // namespace
}  // namespace odestudy
