// The Newton methods' descent on the incremental potential (newton_line_search=potential,
// integrators/stage_newton.hpp): with s = theta h, x, v the old state, w the stage position
// and D frozen at the iterate w_k,
//
//   E_k(w) = |w - x - s v|_M^2 / (2 s^2) + U(w) - (w - x)^T D(w_k) (w - x) / (2 s),
//   grad E_k(w_k) = M (w_k - x - s v) / s^2 - f(w_k, (w_k - x) / s).
//
// Measured here, with E and its gradient computed from the problem's potential and force
// (not from the solver's own arithmetic): the potential is the conservative force's
// (central differences of U against the force); on a stiff small cloth at large steps
// (where plain Newton's full step from the old state increases E) every accepted iterate
// descends: grad E_k . (w_{k+1} - w_k) < 0, and E_k(w_{k+1}) < E_k(w_k), and without
// dampers the one function E decreases strictly along the iterates; the results pass plain
// Newton's stopping test (one plain Newton iteration from the result converges at once) and
// lie within the stopping bounds of plain Newton's root where plain Newton converges; where
// every full step descends E the steps are plain Newton's bit for bit; problems without a
// potential keep plain Newton (auto) or refuse `potential`.
#include <gtest/gtest.h>

#include <Eigen/SparseLU>

#include <cmath>
#include <functional>

#include "newton_runs.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/stage_newton.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

constexpr double kTol = 1e-10;

Parameters options(const std::string& line_search, long max_iterations) {
  return stage_newton_options(line_search, kTol, max_iterations);
}

struct Solve {
  StepStatus status;
  Vec z;
  StepStats stats;
};
// One stage solve from z = y at time t (solve_stage: the initial state at t = 0); on a failure
// z is the last iterate (the k-th with max_iterations = k); trace is called at each iteration
// that takes a step.
Solve solve_stage_from(const Problem& p, const Vec& y, double t, double h, double theta,
                       const std::string& line_search, long max_iterations,
                       std::function<void(const NewtonIterate&)> trace = {}) {
  StageNewton newton(options(line_search, max_iterations));
  newton.init(p, y.size());
  newton.set_trace(std::move(trace));
  Solve s{StepStatus::ok, y, {}};
  s.status = newton.solve(p, t, h, theta, y, s.z, s.stats);
  return s;
}
Solve solve_stage(const Problem& p, double h, double theta, const std::string& line_search,
                  long max_iterations = 100, std::function<void(const NewtonIterate&)> trace = {}) {
  return solve_stage_from(p, p.initial_state(), 0.0, h, theta, line_search, max_iterations,
                          std::move(trace));
}

// E_k and grad E_k from the problem, at the old state y, for the iterate with stage
// position w_k.
struct IncrementalPotential {
  const MechanicalSystem& m;
  Vec x, v, mass;
  double s;
  SpMat D;  // at w_k
  Vec w_k;

  IncrementalPotential(const Problem& p, const Vec& y, double h, double theta, const Vec& z,
                       double t = 0.0)
      : m(*p.mechanical()), s(theta * h) {
    const Eigen::Index n = m.dofs();
    x = y.head(n);
    v = y.tail(n);
    const Vec& w = m.inverse_mass();
    mass = (w.array() > 0.0).select(w.array().inverse(), 0.0).matrix();
    w_k = x + theta * (z.head(n) - x);
    EXPECT_TRUE(m.force_jacobians(t + s, w_k, (w_k - x) / s, nullptr, &D));
  }
  // E_k(w); noise: the bound on its rounding error, dofs eps times its terms' magnitudes.
  double operator()(const Vec& w, double* noise = nullptr) const {
    const Vec inertia = w - x - s * v;
    const Vec moved = w - x;
    const double terms[3] = {0.5 * mass.dot(inertia.cwiseProduct(inertia)) / (s * s),
                             *m.potential(w), -0.5 * moved.dot(D * moved) / s};
    if (noise != nullptr)
      *noise = static_cast<double>(x.size()) * std::numeric_limits<double>::epsilon() *
               (std::abs(terms[0]) + std::abs(terms[1]) + std::abs(terms[2]));
    return terms[0] + terms[1] + terms[2];
  }
  Vec gradient() const {
    Vec f(x.size());
    m.force(0.0, w_k, (w_k - x) / s, f);
    const Vec g = mass.cwiseProduct(w_k - x - s * v) / (s * s) - f;
    return (mass.array() > 0.0).select(g, 0.0);
  }
};

Vec stage_position(const Problem& p, const Vec& y, double theta, const Vec& z) {
  const Eigen::Index n = p.mechanical()->dofs();
  return y.head(n) + theta * (z.head(n) - y.head(n));
}

std::unique_ptr<Problem> stiff_cloth(const std::string& kd) {
  return make_problem("cloth", {"n=6", "ks_structural=1e5", "kd=" + kd, "pinned=corners"});
}

// The potential is the conservative force's: with the dampers at rest (v = 0) and no
// dampers' velocity term, -dU/dx . p by central differences approaches f . p as the
// difference shrinks, its error falling with delta^2 (by at least a factor 50 for a tenth
// of delta, 100 in theory), on a stretched and compressed cloth.
TEST(NewtonPotential, PotentialIsTheConservativeForces) {
  auto cloth = stiff_cloth("2");
  const MechanicalSystem& m = *cloth->mechanical();
  const Eigen::Index n = m.dofs();
  Vec x = cloth->initial_state().head(n);
  Vec p(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    x[i] += 0.02 * std::sin(1.7 * static_cast<double>(i));  // some springs stretched, some not
    p[i] = std::cos(0.9 * static_cast<double>(i));
  }
  Vec f(n);
  m.force(0.0, x, Vec::Zero(n), f);
  const double exact = -f.dot(p);
  double error[2];
  const double deltas[2] = {1e-3, 1e-4};
  for (int k = 0; k < 2; ++k) {
    const double d = deltas[k];
    error[k] = std::abs((*m.potential(x + d * p) - *m.potential(x - d * p)) / (2.0 * d) - exact);
  }
  EXPECT_GT(error[0], 0.0);
  EXPECT_LT(error[1], error[0] / 50.0) << error[0] << " " << error[1];
}

// The iterates of a stage solve on `cloth` from z = y, each the k-th of a solve capped at k:
// each accepted iterate descends the E of the iterate before it, checked where the predicted
// change grad E_k . (w_{k+1} - w_k) exceeds E's rounding error (only the last iterations
// near the root do not) and not on the converging step (taken whole by the stopping test).
// Returns the iterations of the converged solve; its result passes plain Newton's stopping
// test (one plain Newton iteration from it converges).
long check_descent(const Problem& cloth, double h, double theta) {
  const std::string at = "theta " + std::to_string(theta) + " h " + std::to_string(h);
  const Vec y = cloth.initial_state();
  Vec z = y;  // z_0
  long k = 1;
  long checked = 0;
  for (; k <= 100; ++k) {
    const Solve capped = solve_stage(cloth, h, theta, "potential", k);
    if (capped.status == StepStatus::ok) break;
    EXPECT_EQ(capped.status, StepStatus::nonlinear_solve_failed) << capped.stats.message;
    const IncrementalPotential e(cloth, y, h, theta, z);
    const Vec w_next = stage_position(cloth, y, theta, capped.z);
    double noise = 0.0;
    const double e_k = e(e.w_k, &noise);
    const double slope = e.gradient().dot(w_next - e.w_k);
    if (std::abs(slope) > noise) {
      ++checked;
      EXPECT_LT(slope, 0.0) << at << " iterate " << k;
      EXPECT_LT(e(w_next), e_k) << at << " iterate " << k;
    }
    z = capped.z;
  }
  EXPECT_GE(checked, 2) << at;
  // Every step here is taken by E's Armijo test or the definite direction, none by the
  // contraction test (which the checks above would not cover).
  long contracting = 0;
  const Solve full = solve_stage(cloth, h, theta, "potential", 100, [&](const NewtonIterate& i) {
    contracting += i.full_step && !std::isnan(i.contraction) ? 1 : 0;
  });
  EXPECT_EQ(contracting, 0) << at;
  EXPECT_EQ(full.status, StepStatus::ok) << at << ": " << full.stats.message;
  EXPECT_EQ(full.stats.newton_iterations, k) << at;
  StageNewton plain(options("none", 1));
  plain.init(cloth, y.size());
  Vec again = full.z;
  StepStats stats;
  EXPECT_EQ(plain.solve(cloth, 0.0, h, theta, y, again, stats), StepStatus::ok)
      << at << ": " << stats.message;
  return k;
}

// On the stiff cloth at h = 0.05 ... 0.2, both methods: descent, convergence, plain Newton's
// stopping test at the result. At h = 0.2 plain Newton's first full step increases E, and
// the definite direction (a Cholesky factorization) is taken there.
TEST(NewtonPotential, AcceptedIteratesDescendE) {
  auto cloth = stiff_cloth("2");
  const Vec y = cloth->initial_state();
  for (const double theta : {1.0, 0.5}) {
    for (const double h : {0.05, 0.1, 0.2}) check_descent(*cloth, h, theta);
    const Solve one = solve_stage(*cloth, 0.2, theta, "none", 1);
    const IncrementalPotential e(*cloth, y, 0.2, theta, y);
    EXPECT_GT(e(stage_position(*cloth, y, theta, one.z)), e(e.w_k)) << theta;
    EXPECT_GT(solve_stage(*cloth, 0.2, theta, "potential").stats.factorizations, 0) << theta;
  }
}

// Without dampers D = 0 and every E_k is the same function E: the iterates decrease E itself.
TEST(NewtonPotential, UndampedIteratesDecreaseOneFunction) {
  auto cloth = stiff_cloth("0");
  const Vec y = cloth->initial_state();
  for (const double theta : {1.0, 0.5}) {
    EXPECT_EQ(IncrementalPotential(*cloth, y, 0.2, theta, y).D.norm(), 0.0);
    check_descent(*cloth, 0.2, theta);
  }
}

// Where plain Newton converges on the stiff cloth (h = 0.05), the descent finds its root:
// both results passed the stopping test |dz|_inf <= tol (1 + |z|_inf) on a quadratically
// converging last update, which bounds each one's error, so they differ by at most two
// such bounds.
TEST(NewtonPotential, SameRootAsPlainNewton) {
  auto cloth = stiff_cloth("2");
  for (const double theta : {1.0, 0.5}) {
    const double h = 0.05;
    const Solve plain = solve_stage(*cloth, h, theta, "none");
    const Solve descent = solve_stage(*cloth, h, theta, "potential");
    ASSERT_EQ(plain.status, StepStatus::ok) << plain.stats.message;
    ASSERT_EQ(descent.status, StepStatus::ok) << descent.stats.message;
    const double bound = 2.0 * kTol * (1.0 + plain.z.lpNorm<Eigen::Infinity>());
    EXPECT_LE((plain.z - descent.z).lpNorm<Eigen::Infinity>(), bound) << theta;
    // The step did something: far more than the bound from the old state.
    EXPECT_GT((plain.z - cloth->initial_state()).lpNorm<Eigen::Infinity>(), 1e6 * bound);
  }
}

// A mild problem (the pinned, damped n = 6 cloth at h = 1/240): every full Newton step
// descends E, so no backtrack, no Cholesky factorization, and the steps are plain Newton's
// bit for bit; `auto` (the default) is `potential` on the cloth.
TEST(NewtonPotential, PlainNewtonsStepsWhereFullStepsDescend) {
  auto cloth = make_problem("cloth", {"n=6", "kd=2", "pinned=corners"});
  const double h = 1.0 / 240.0;
  for (const std::string method : {"implicit-euler", "implicit-midpoint"}) {
    std::vector<NewtonRun> runs;
    for (const std::string search : {"potential", "none", "auto"}) {
      Parameters o(find_integrator(method)->options);
      o.set("newton_line_search", search);
      runs.push_back(run_newton_steps(*cloth, method, o, h, 10));
      ASSERT_EQ(runs.back().states.size(), 10U) << method << " " << search;
    }
    EXPECT_EQ(runs[0].backtracks, 0) << method;
    EXPECT_EQ(runs[0].linear_solves, runs[1].linear_solves) << method;  // no Cholesky solves
    for (std::size_t k = 0; k < 10; ++k) {
      EXPECT_EQ(runs[0].states[k], runs[1].states[k]) << method << " step " << k;
      EXPECT_EQ(runs[0].states[k], runs[2].states[k]) << method << " step " << k;
      EXPECT_GT(runs[0].iterations[k], 1) << method;  // Newton iterated
    }
  }
  // auto is potential on the stiff cloth too, where they leave plain Newton's path.
  auto stiff = stiff_cloth("2");
  const Solve a = solve_stage(*stiff, 0.2, 1.0, "auto");
  const Solve p = solve_stage(*stiff, 0.2, 1.0, "potential");
  EXPECT_EQ(a.z, p.z);
  EXPECT_GT(a.stats.factorizations, 0);
}

// Problems without a potential: `auto` is plain Newton bit for bit, `potential` is refused.
TEST(NewtonPotential, ProblemsWithoutPotentialKeepPlainNewton) {
  for (const std::string name : {"damped-spring", "exponential-decay", "rotating-field"}) {
    auto problem = make_problem(name);
    for (const std::string method : {"implicit-euler", "implicit-midpoint"}) {
      Parameters o(find_integrator(method)->options);
      o.set("newton_line_search", "potential");
      const auto why = make_integrator(method, o)->not_applicable(*problem);
      ASSERT_TRUE(why.has_value()) << name;
      EXPECT_NE(why->find("newton_line_search=potential"), std::string::npos) << *why;
      const double h = 0.05;
      std::vector<NewtonRun> runs;
      for (const std::string search : {"auto", "none"}) {
        Parameters q(find_integrator(method)->options);
        q.set("newton_line_search", search);
        runs.push_back(run_newton_steps(*problem, method, q, h, 5));
      }
      ASSERT_EQ(runs[0].states.size(), runs[1].states.size());
      for (std::size_t k = 0; k < runs[0].states.size(); ++k)
        EXPECT_EQ(runs[0].states[k], runs[1].states[k]) << name << " " << method;
    }
  }
  // The cloth with finite-difference Jacobians: refused as well.
  auto cloth = make_problem("cloth", {"n=4"});
  Parameters o(find_integrator("implicit-euler")->options);
  o.set("newton_line_search", "potential");
  o.set("jacobian", "finite-difference");
  EXPECT_TRUE(make_integrator("implicit-euler", o)->not_applicable(*cloth).has_value());
}

// The contraction test (stage_newton.hpp, step 2), measured where it is needed: step 18 of the
// default n = 64 cloth under implicit-euler at h = 1/60 (before it, that step failed at the cap
// of 100 iterations: near the root the full Newton steps rose E_k's linear model by a few
// rounding errors, E could not resolve the rest, and the definite direction crept away from
// the root; README, "Newton systems"). The step converges; at every step taken by the
// contraction test E_k did not rise beyond its rounding error, and the simplified Newton step
// from an independent factorization (the 2n system I - h J from the problem's Jacobian, Eigen's
// SparseLU) is at most 3/4 of the Newton step, in the scaled norm |S dz|_2; one plain Newton
// iteration from the result passes the stopping test.
TEST(NewtonPotential, ContractingStepsConvergeNearTheRootSlow) {
  auto cloth = make_problem("cloth", {"n=64"});
  const double h = 1.0 / 60.0;
  const double theta = 1.0;
  const long before = 17;
  NewtonRun run = run_newton_steps(
      *cloth, "implicit-euler", Parameters(find_integrator("implicit-euler")->options), h, before);
  ASSERT_EQ(run.states.size(), static_cast<std::size_t>(before));
  const Vec y = run.states.back();
  const double t = h * static_cast<double>(before);
  struct Contracting {
    Vec z, next;
    double contraction;
  };
  std::vector<Contracting> steps;
  const Solve step =
      solve_stage_from(*cloth, y, t, h, theta, "auto", 100, [&](const NewtonIterate& i) {
        if (i.full_step && !std::isnan(i.contraction))
          steps.push_back({*i.state, *i.next, i.contraction});
      });
  ASSERT_EQ(step.status, StepStatus::ok) << step.stats.message;
  ASSERT_GE(steps.size(), 1U);
  const Eigen::Index n = y.size();
  const Eigen::Index dofs = n / 2;
  const auto g_of = [&](const Vec& z) {  // G(z) = z - y - h f(t + h, y + theta (z - y))
    Vec f(n);
    cloth->rhs(t + theta * h, y + theta * (z - y), f);
    return Vec(z - y - h * f);
  };
  const auto scaled = [&](const Vec& dz) {  // |S dz|_2
    return std::sqrt(dz.head(dofs).squaredNorm() / (theta * h * theta * h) +
                     dz.tail(dofs).squaredNorm());
  };
  for (const Contracting& c : steps) {
    const IncrementalPotential e(*cloth, y, h, theta, c.z, t);
    double noise = 0.0;
    const double e_k = e(e.w_k, &noise);
    EXPECT_LE(e(stage_position(*cloth, y, theta, c.next)), e_k + noise);
    SpMat J;
    ASSERT_TRUE(cloth->jacobian(t + theta * h, y + theta * (c.z - y), J));
    SpMat A(n, n);
    A.setIdentity();
    A -= (theta * h) * J;
    Eigen::SparseLU<SpMat> lu(A);
    ASSERT_EQ(lu.info(), Eigen::Success);
    const Vec dz = lu.solve(-g_of(c.z));
    const Vec simplified = lu.solve(-g_of(c.next));
    const double contraction = scaled(simplified) / scaled(dz);
    EXPECT_LE(contraction, 0.75) << "the solver's " << c.contraction;
  }
  StageNewton plain(options("none", 1));
  plain.init(*cloth, n);
  Vec again = step.z;
  StepStats stats;
  EXPECT_EQ(plain.solve(*cloth, t, h, theta, y, again, stats), StepStatus::ok) << stats.message;
}

}  // namespace
}  // namespace odestudy
