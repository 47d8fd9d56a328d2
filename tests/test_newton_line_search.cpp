// The Newton methods' globalization (integrators/stage_newton.hpp): a backtracking line search
// on phi(z) = 1/2 |S G(z)|^2, S = diag(I / (theta h), I) on y = [x; v].
//
// Measured here: on a stiff small cloth at a large step, plain Newton from z = y fails and the
// line search converges to the same stopping test; the accepted iterate satisfies the stage
// equation G(z) = z - y - h f(t + theta h, y + theta (z - y)) = 0 within the bound the stopping
// test gives, |G(z)|_inf <= |dG/dz|_inf tol (1 + |z|_inf) (the last update dz bounds the
// error z - z* once Newton converges quadratically, and G(z) = dG/dz (z - z*) to first order);
// phi decreases strictly along the accepted iterates (Armijo: phi_{k+1} <= (1 - 2 c alpha)
// phi_k); and the counters count: each rejected trial is one right-hand side, so on a
// converged step with the analytic Jacobian the evaluations are 1 (at z = y) + the iterations
// before the last (each accepted trial) + the backtracks. On a mild problem no trial is
// rejected and the iterates are plain Newton's bit for bit.
#include <gtest/gtest.h>

#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/stage_newton.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

constexpr double kTol = 1e-10;

Parameters newton_options(const std::string& line_search, long max_iterations = 20) {
  Parameters o(StageNewton::options());
  o.set("newton_line_search", line_search);
  o.set_value("newton_tol", kTol);
  o.set("newton_max", std::to_string(max_iterations));
  return o;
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
  Solve s{StepStatus::ok, Vec(y.size()), {}, 0};
  const long before = p.counters().rhs;
  s.status = newton.solve(p, 0.0, h, theta, y, s.z, s.stats);
  s.rhs_evals = p.counters().rhs - before;
  return s;
}

// A stiff small cloth at a large step: 6 x 6 particles, stiff structural springs, dampers,
// two corners pinned, h = 0.2 s.
std::unique_ptr<Problem> stiff_cloth() {
  return make_problem("cloth", {"n=6", "ks_structural=1e5", "kd=2", "pinned=corners"});
}
constexpr double kLargeStep = 0.2;

TEST(NewtonLineSearch, ConvergesWherePlainNewtonFails) {
  auto cloth = stiff_cloth();
  const Vec y = cloth->initial_state();
  for (const double theta : {1.0, 0.5}) {
    const Solve plain = solve_stage(*cloth, kLargeStep, theta, "none");
    EXPECT_EQ(plain.status, StepStatus::nonlinear_solve_failed) << theta;
    EXPECT_EQ(plain.stats.line_search_backtracks, 0) << theta;
    const Solve armijo = solve_stage(*cloth, kLargeStep, theta, "armijo");
    ASSERT_EQ(armijo.status, StepStatus::ok) << theta << ": " << armijo.stats.message;
    EXPECT_GT(armijo.stats.line_search_backtracks, 0) << theta;
    // The same stopping test: the last update passed it.
    EXPECT_LE(armijo.stats.last_residual, kTol * (1.0 + armijo.z.lpNorm<Eigen::Infinity>()))
        << theta;
    // The accepted iterate satisfies the stage equation to the stopping tolerance.
    const Residual r = stage_residual(*cloth, 0.0, kLargeStep, theta, y, armijo.z);
    const double bound = newton_matrix_norm(*cloth, 0.0, kLargeStep, theta, y, armijo.z) * kTol *
                         (1.0 + armijo.z.lpNorm<Eigen::Infinity>());
    EXPECT_LE(r.inf, bound) << theta;
    // The step did something: the residual of the predictor z = y is far above it.
    EXPECT_GT(stage_residual(*cloth, 0.0, kLargeStep, theta, y, y).inf, 1e6 * bound) << theta;
    // Counters: one right-hand side at z = y, one for each accepted trial before the last
    // iteration (whose step passed the test and was taken unevaluated), one per backtrack.
    EXPECT_EQ(armijo.rhs_evals,
              1 + (armijo.stats.newton_iterations - 1) + armijo.stats.line_search_backtracks)
        << theta;
  }
}

// The same globalized iterates through the 2n system: the same counts.
TEST(NewtonLineSearch, FullSystemTakesTheSameSteps) {
  auto cloth = stiff_cloth();
  for (const double theta : {1.0, 0.5}) {
    const Solve block = solve_stage(*cloth, kLargeStep, theta, "armijo", 20, "auto");
    const Solve full = solve_stage(*cloth, kLargeStep, theta, "armijo", 20, "full");
    ASSERT_EQ(full.status, StepStatus::ok) << theta << ": " << full.stats.message;
    EXPECT_EQ(block.stats.newton_iterations, full.stats.newton_iterations) << theta;
    EXPECT_EQ(block.stats.line_search_backtracks, full.stats.line_search_backtracks) << theta;
  }
}

// phi strictly decreases along the accepted iterates: the k-th iterate is what a solve capped
// at k iterations leaves in z.
TEST(NewtonLineSearch, MeritDecreasesAlongAcceptedSteps) {
  auto cloth = stiff_cloth();
  const Vec y = cloth->initial_state();
  for (const double theta : {1.0, 0.5}) {
    const Solve converged = solve_stage(*cloth, kLargeStep, theta, "armijo");
    ASSERT_EQ(converged.status, StepStatus::ok) << theta;
    const long iterations = converged.stats.newton_iterations;
    ASSERT_GT(iterations, 2) << theta;
    double phi = stage_residual(*cloth, 0.0, kLargeStep, theta, y, y).scaled_squared;
    // The last iteration's step is taken without the line search: iterates 1 .. iterations - 1.
    for (long k = 1; k < iterations; ++k) {
      const Solve capped = solve_stage(*cloth, kLargeStep, theta, "armijo", k);
      ASSERT_EQ(capped.status, StepStatus::nonlinear_solve_failed) << theta << " " << k;
      const double phi_k =
          stage_residual(*cloth, 0.0, kLargeStep, theta, y, capped.z).scaled_squared;
      EXPECT_LT(phi_k, phi) << "theta " << theta << " iterate " << k;
      phi = phi_k;
    }
  }
}

// A mild problem (the pinned, damped n = 6 cloth at h = 1/60): every full step passes
// Armijo, no backtracks, and the steps are plain Newton's bit for bit.
TEST(NewtonLineSearch, NoBacktracksAndPlainNewtonsStepsOnMildCloth) {
  auto cloth = make_problem("cloth", {"n=6", "kd=2", "pinned=corners"});
  const double h = 1.0 / 60.0;
  for (const std::string method : {"implicit-euler", "implicit-midpoint"}) {
    std::vector<Vec> states[2];
    long newton[2] = {0, 0};
    long backtracks[2] = {0, 0};
    const std::string searches[2] = {"armijo", "none"};
    for (int i = 0; i < 2; ++i) {
      Parameters o(find_integrator(method)->options);
      o.set("newton_line_search", searches[i]);
      auto m = make_integrator(method, o);
      Vec y = cloth->initial_state();
      m->init(*cloth, 0.0, y);
      for (long k = 0; k < 10; ++k) {
        StepStats stats;
        ASSERT_EQ(m->step(*cloth, h * static_cast<double>(k), h, y, stats), StepStatus::ok)
            << method << " " << searches[i] << ": " << stats.message;
        newton[i] += stats.newton_iterations;
        backtracks[i] += stats.line_search_backtracks;
        states[i].push_back(y);
      }
    }
    EXPECT_EQ(backtracks[0], 0) << method;
    EXPECT_EQ(backtracks[1], 0) << method;
    EXPECT_EQ(newton[0], newton[1]) << method;
    EXPECT_GT(newton[0], 10) << method;  // more than one iteration a step: Newton iterated
    for (std::size_t k = 0; k < states[0].size(); ++k)
      EXPECT_EQ(states[0][k], states[1][k]) << method << " step " << k;
  }
}

}  // namespace
}  // namespace odestudy
