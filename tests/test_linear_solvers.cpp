// The linear solvers of implicit-euler-cg and baraff-witkin (integrators/linearized_implicit.hpp,
// integrators/sparse_cholesky.hpp): each gives the step of a dense solve of
// A = M - c h D - h^2 K to its tolerance, the counters say what was done (iterations,
// factorizations, fallbacks), a CG at its cap falls back to the direct solve, and the default
// cloth runs at h = 1/60.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <array>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "cli_run.hpp"
#include "linearized_runs.hpp"
#include "odestudy/integrators/linearized_implicit.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/sparse_cholesky.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
const std::vector<std::string> kSolvers = {"jacobi", "ic", "cholmod", "factor-pcg", "mg"};

// The step of the linearized implicit method by a dense Cholesky solve of A dv = b, with A's
// condition number (for the error bound of an iterative solve).
struct DenseStep {
  Vec y;
  double dv_norm = 0.0;
  double condition = 0.0;
};

DenseStep dense_step(const Problem& p, const Vec& y, double h, bool implicit_damping) {
  const MechanicalSystem& m = *p.mechanical();
  const Eigen::Index n = m.dofs();
  Vec x(n), v(n), f(n);
  m.split(y, x, v);
  m.force(0.0, x, v, f);
  SpMat K, D;
  m.force_jacobians(0.0, x, v, &K, &D, Stiffness::spring_definite);
  const Vec& w = m.inverse_mass();
  Eigen::MatrixXd A = -h * h * Eigen::MatrixXd(K);
  if (implicit_damping) A -= h * Eigen::MatrixXd(D);
  Vec b = h * (f + h * (K * v));
  for (Eigen::Index i = 0; i < n; ++i) {
    if (w[i] > 0.0) {
      A(i, i) += 1.0 / w[i];
      continue;
    }
    A.row(i).setZero();  // fixed DOF: dv = 0
    A.col(i).setZero();
    A(i, i) = 1.0;
    b[i] = 0.0;
  }
  const Eigen::LLT<Eigen::MatrixXd> llt(A);
  const Vec dv = llt.solve(b);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(A, Eigen::EigenvaluesOnly);
  DenseStep s;
  s.condition = eig.eigenvalues().maxCoeff() / eig.eigenvalues().minCoeff();
  s.dv_norm = dv.norm();
  const Vec v1 = v + dv;
  const Vec x1 = x + h * v1;
  s.y.resize(y.size());
  m.join(x1, v1, s.y);
  return s;
}

// A small cloth, fallen for a few frames (stretched, moving) so that D and the velocity terms
// matter.
struct FallenCloth {
  std::unique_ptr<Problem> p = make_problem("cloth", {"n=6"});
  Vec y = p->initial_state();
  FallenCloth() { fall(*p, {"solver=cholmod"}, 10, y); }
};

TEST(LinearSolvers, EachGivesTheDenseSolvesStep) {
  const FallenCloth c;
  const double tol = 1e-10;
  for (const std::string name : {"implicit-euler-cg", "baraff-witkin"}) {
    const bool implicit_damping = name == "baraff-witkin";
    // implicit-euler-cg's explicit dampers limit h (its header); a tenth of a frame is stable.
    const double h = implicit_damping ? kFrame : 1e-3;
    for (const std::string& solver : kSolvers) {
      SCOPED_TRACE(name + " solver=" + solver);
      // refactor_iter: factor-pcg's CG runs to convergence even where a refactorization
      // would be cheaper (at n = 6, it costs fewer iterations than the CG needs).
      auto m = method(name, {"solver=" + solver, fmt::format("cg_tol={}", tol),
                             solver == "factor-pcg" ? "refactor_iter=1000" : "refactor_iter=0"});
      Vec y = c.y;
      m->init(*c.p, 0.0, y);
      // Two steps: factor-pcg solves the first directly and the second by CG with the first
      // step's factor.
      StepStats first;
      ASSERT_EQ(m->step(*c.p, 0.0, h, y, first), StepStatus::ok) << first.message;
      const DenseStep dense = dense_step(*c.p, y, h, implicit_damping);
      StepStats second;
      ASSERT_EQ(m->step(*c.p, 0.0, h, y, second), StepStatus::ok) << second.message;
      // |dv - dv*| <= cond(A) (|r| / |b|) |dv*| for an iterative solve, and cond(A) n eps |dv*|
      // for a backward-stable direct one (the dense solve's own error included). The error in
      // v is that in dv, in x h times it.
      const bool direct = solver == "cholmod";
      const double n = static_cast<double>(c.y.size() / 2);
      const double bound =
          dense.condition * ((direct ? 0.0 : tol) + 2.0 * n * kEps) * dense.dv_norm;
      EXPECT_LE((y - dense.y).norm(), (1.0 + h) * bound) << "cond(A) = " << dense.condition;
      EXPECT_EQ(second.linear_solves, 1);
      EXPECT_EQ(second.solver_fallbacks, 0);
      EXPECT_EQ(second.linear_iterations > 0, !direct) << second.linear_iterations;
      // mg: its coarsest level's factorization.
      EXPECT_EQ(second.factorizations, solver == "ic" || solver == "mg" || direct ? 1 : 0);
    }
  }
}

// Over a minute of frames of the default cloth's fall (n = 16): the counters per solver.
TEST(LinearSolvers, CountersSayWhatEachSolverDid) {
  auto p = make_problem("cloth", {"n=16"});
  const long steps = 60;
  for (const std::string& solver : kSolvers) {
    SCOPED_TRACE(solver);
    Vec y = p->initial_state();
    const StepStats stats = fall(*p, {"solver=" + solver}, steps, y);
    EXPECT_EQ(stats.linear_solves, steps);
    EXPECT_EQ(stats.solver_fallbacks, 0);
    if (solver == "jacobi") {
      EXPECT_EQ(stats.factorizations, 0);
      EXPECT_GT(stats.linear_iterations, steps);
    } else if (solver == "ic" || solver == "cholmod" || solver == "mg") {
      EXPECT_EQ(stats.factorizations, steps);
      EXPECT_EQ(stats.linear_iterations > 0, solver != "cholmod");
    } else {
      // The factor is reused: fewer factorizations than steps, CG in between.
      EXPECT_GE(stats.factorizations, 1);
      EXPECT_LT(stats.factorizations, steps);
      EXPECT_GT(stats.linear_iterations, 0);
    }
  }
}

// A CG capped below what it needs: every step falls back to CHOLMOD, is counted, and the run
// is the direct solver's; without the fallback the first step fails. n = 24: above mg's
// coarsest size, so that its CG needs more than one iteration.
TEST(LinearSolvers, CgAtItsCapFallsBackToTheFactorization) {
  auto p = make_problem("cloth", {"n=24"});
  const long steps = 20;
  // From a fallen, moving state (the first step from rest is easy: b is gravity alone).
  Vec y0 = p->initial_state();
  fall(*p, {"solver=cholmod"}, 5, y0);
  Vec direct_y = y0;
  fall(*p, {"solver=cholmod"}, steps, direct_y);
  for (const std::string solver : {"jacobi", "ic", "mg"}) {
    SCOPED_TRACE(solver);
    Vec y = y0;
    const StepStats stats = fall(*p, {"solver=" + solver, "cg_max_iter=2"}, steps, y);
    EXPECT_EQ(stats.solver_fallbacks, steps);
    EXPECT_EQ(stats.linear_iterations, 2 * steps);
    // ic's and mg's own (mg: the coarsest level's) and the fallback's.
    EXPECT_EQ(stats.factorizations, (solver == "jacobi" ? 1 : 2) * steps);
    EXPECT_EQ(y, direct_y) << "the fallback is the direct solve";

    auto strict = method("baraff-witkin", {"solver=" + solver, "cg_max_iter=2", "fallback=false"});
    Vec z = y0;
    strict->init(*p, 0.0, z);
    StepStats failed;
    EXPECT_EQ(strict->step(*p, 0.0, kFrame, z, failed), StepStatus::linear_solve_failed);
    EXPECT_NE(failed.message.find("did not converge in 2 iterations"), std::string::npos)
        << failed.message;
  }
}

// An indefinite A (the notes' K with compressed springs, definite=false, at a large step):
// CHOLMOD says so, and the step fails with that reason.
TEST(LinearSolvers, DirectSolveReportsAnIndefiniteMatrix) {
  auto p = make_problem("cloth", {"n=6", "prestretch=-0.2"});
  auto m = method("implicit-euler-cg", {"solver=cholmod", "definite=false"});
  Vec y = p->initial_state();
  m->init(*p, 0.0, y);
  StepStats stats;
  ASSERT_EQ(m->step(*p, 0.0, 0.05, y, stats), StepStatus::linear_solve_failed);
  EXPECT_NE(stats.message.find("not positive definite"), std::string::npos) << stats.message;
}

// The pattern of baraff-witkin's A on p's initial state (the values unfilled).
ImplicitSystemMatrix system_pattern(const Problem& p) {
  const MechanicalSystem& m = *p.mechanical();
  Vec x(m.dofs()), v(m.dofs());
  m.split(p.initial_state(), x, v);
  SpMat K, D;
  m.force_jacobians(0.0, x, v, &K, &D, Stiffness::spring_definite);
  ImplicitSystemMatrix A;
  A.build(K, &D, m.inverse_mass());
  return A;
}

// solver=auto, the default: on a planar network IC(0) CG below kAutoIcDofs unknowns,
// multigrid CG from there; on a network spanning three directions IC(0) CG at any size.
TEST(LinearSolvers, AutoPicksBySizeAndDimension) {
  const double crossover = static_cast<double>(kAutoIcDofs);
  EXPECT_EQ(chosen_solver(LinearSolver::automatic, crossover - 1.0, 2), LinearSolver::ic);
  EXPECT_EQ(chosen_solver(LinearSolver::automatic, crossover, 2), LinearSolver::mg);
  EXPECT_EQ(chosen_solver(LinearSolver::automatic, crossover, 3), LinearSolver::ic);
  EXPECT_EQ(chosen_solver(LinearSolver::automatic, 1e9, 3), LinearSolver::ic);
  for (LinearSolver s : {LinearSolver::jacobi, LinearSolver::ic, LinearSolver::cholmod,
                         LinearSolver::factor_pcg, LinearSolver::mg})
    for (int dimensions : {2, 3}) {
      EXPECT_EQ(chosen_solver(s, 1.0, dimensions), s);
      EXPECT_EQ(chosen_solver(s, 1e9, dimensions), s);
    }
  // The dimensions come from the initial positions: the flat cloth spans 2, a body 3.
  EXPECT_EQ(find_problem("cloth")->size(make_problem("cloth", {"n=8"})->parameters()).dimensions,
            2);
  {
    auto cloth = make_problem("cloth", {"n=8"});
    const MechanicalSystem& m = *cloth->mechanical();
    Vec x(m.dofs()), v(m.dofs());
    m.split(cloth->initial_state(), x, v);
    EXPECT_EQ(spanned_dimensions(x), 2);
  }
  {
    auto body = make_problem("softbody", {"spacing=0.12"});
    const MechanicalSystem& m = *body->mechanical();
    Vec x(m.dofs()), v(m.dofs());
    m.split(body->initial_state(), x, v);
    EXPECT_EQ(spanned_dimensions(x), 3);
  }
  EXPECT_EQ(Parameters(find_integrator("baraff-witkin")->options).choice("solver"), "auto");
  EXPECT_EQ(Parameters(find_integrator("implicit-euler-cg")->options).choice("solver"), "auto");
}

// The run and the memory estimate of solver=auto are the chosen solver's, bit for bit.
void expect_auto_runs(const std::string& problem, const std::string& parameter,
                      const std::string& chosen, long steps) {
  SCOPED_TRACE(problem + " " + parameter);
  auto p = make_problem(problem, {parameter});
  auto automatic = method("baraff-witkin", {});
  auto explicitly = method("baraff-witkin", {"solver=" + chosen});
  Vec y_auto = p->initial_state();
  Vec y_chosen = y_auto;
  automatic->init(*p, 0.0, y_auto);
  explicitly->init(*p, 0.0, y_chosen);
  EXPECT_EQ(solver_name(dynamic_cast<const LinearizedImplicitEuler&>(*automatic).solver()), chosen);
  StepStats auto_stats, chosen_stats;
  for (long k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * kFrame;
    ASSERT_EQ(automatic->step(*p, t, kFrame, y_auto, auto_stats), StepStatus::ok);
    ASSERT_EQ(explicitly->step(*p, t, kFrame, y_chosen, chosen_stats), StepStatus::ok);
  }
  EXPECT_EQ(y_auto, y_chosen);
  EXPECT_EQ(auto_stats.linear_iterations, chosen_stats.linear_iterations);
  EXPECT_EQ(auto_stats.factorizations, chosen_stats.factorizations);
  EXPECT_GT(auto_stats.linear_iterations, 0);  // both are CGs
  if (!find_problem(problem)->size) return;    // no memory estimate for this problem
  const NetworkSize size = find_problem(problem)->size(p->parameters());
  const IntegratorEntry& entry = *find_integrator("baraff-witkin");
  Parameters o(entry.options);
  const double auto_bytes = entry.memory(size, o);
  o.set("solver", chosen);
  EXPECT_EQ(auto_bytes, entry.memory(size, o));
}

TEST(LinearSolvers, AutoRunsIcBelowTheCrossover) {
  expect_auto_runs("cloth", "n=16", "ic", 20);
}
// n = 32: 3 * 32^2 = kAutoIcDofs unknowns, the first cloth that takes the multigrid CG.
TEST(LinearSolvers, AutoRunsMgFromTheCrossover) {
  expect_auto_runs("cloth", "n=32", "mg", 5);
}
// A soft body of more than kAutoIcDofs unknowns (spacing 0.08: 17445) spans three directions
// and takes ic.
TEST(LinearSolvers, AutoRunsIcOnASoftBody) {
  expect_auto_runs("softbody", "spacing=0.08", "ic", 3);
}

// factor-pcg cuts a CG at the factorization's cost (factorization_iterations) and solves that
// step by a new factor; the steps after a cut are
// direct, 1, 2, 4, ... of them. On the default cloth's fall (n = 16) at h = 1/60, per step.
TEST(LinearSolvers, FactorPcgCutsTheCgAtTheFactorizationsCost) {
  auto p = make_problem("cloth", {"n=16"});
  Vec y = p->initial_state();
  const ImplicitSystemMatrix A = system_pattern(*p);
  SparseCholesky cholesky;
  cholesky.analyze(A.matrix());
  const long cost = std::max(1L, std::lround(factorization_iterations(
                                     cholesky.factorization_flops(), cholesky.factor_entries(),
                                     static_cast<double>(A.matrix().nonZeros()))));
  auto pcg = method("baraff-witkin", {"solver=factor-pcg"});
  pcg->init(*p, 0.0, y);
  StepStats total;
  long cuts = 0, direct_run = 0, expected_run = 1;
  for (long k = 0; k < 60; ++k) {
    const StepStats before = total;
    ASSERT_EQ(pcg->step(*p, static_cast<double>(k) * kFrame, kFrame, y, total), StepStatus::ok)
        << total.message;
    const long iterations = total.linear_iterations - before.linear_iterations;
    const long factorizations = total.factorizations - before.factorizations;
    EXPECT_LE(iterations, cost) << "step " << k;
    EXPECT_EQ(total.linear_solves - before.linear_solves, 1);
    if (direct_run > 0) {  // after a cut: a refactorization without CG
      EXPECT_EQ(iterations, 0) << "step " << k;
      EXPECT_EQ(factorizations, 1) << "step " << k;
      --direct_run;
    } else if (iterations > 0 && factorizations == 1) {  // the cut: a new factor solves it
      EXPECT_EQ(iterations, cost) << "step " << k;
      ++cuts;
      direct_run = expected_run;
      expected_run = std::min(2 * expected_run, kMaxDirectRun);
    } else if (iterations > 0) {  // a CG that converged with the old factor
      EXPECT_EQ(factorizations, 0) << "step " << k;
      expected_run = 1;
    }
  }
  EXPECT_EQ(total.solver_fallbacks, 0);
  EXPECT_GT(cuts, 0) << "the old factor loses on this fall";
  RecordProperty("cut_at_iterations", static_cast<int>(cost));
  RecordProperty("cuts", static_cast<int>(cuts));
  RecordProperty("factorizations", static_cast<int>(total.factorizations));
}

// The symbolic analysis keeps whichever of AMD and METIS fills less (CHOLMOD's choice among
// the orderings tried, by the factor's entries). At n = 128 CHOLMOD's default would have
// stopped after AMD (under 500 flops an entry of its factor), and METIS fills less.
TEST(LinearSolvers, AnalysisKeepsTheOrderingThatFillsLess) {
  for (int n : {32, 128}) {
    SCOPED_TRACE(n);
    const ImplicitSystemMatrix A = system_pattern(*make_problem("cloth", {fmt::format("n={}", n)}));
    SparseCholesky cholesky;
    cholesky.analyze(A.matrix());
    // Each ordering alone.
    auto alone = [&](SparseCholesky::Ordering ordering) {
      SparseCholesky c;
      c.analyze(A.matrix(), ordering);
      return std::array<double, 2>{c.factor_nonzeros(), c.factorization_flops()};
    };
    const auto amd = alone(SparseCholesky::Ordering::amd);
    const auto metis = alone(SparseCholesky::Ordering::metis);
    EXPECT_EQ(cholesky.ordering(), metis[0] < amd[0] ? "metis" : "amd");
    EXPECT_EQ(cholesky.factor_nonzeros(), std::min(amd[0], metis[0]));
    EXPECT_EQ(cholesky.factorization_flops(), metis[0] < amd[0] ? metis[1] : amd[1]);
    if (n == 128) {
      EXPECT_LT(amd[1], 500.0 * amd[0]) << "CHOLMOD's default stops at AMD here";
      EXPECT_LT(metis[0], amd[0]);
    }
  }
}

// IC(0) is exact where the factor has no fill: on a tridiagonal SPD matrix L L^T = A.
TEST(LinearSolvers, IncompleteCholeskyIsExactWithoutFill) {
  const Eigen::Index n = 50;
  SpMat A(n, n);
  std::vector<Eigen::Triplet<double>> t;
  for (Eigen::Index i = 0; i < n; ++i) {
    t.emplace_back(i, i, 2.5);
    if (i > 0) {
      t.emplace_back(i, i - 1, -1.0);
      t.emplace_back(i - 1, i, -1.0);
    }
  }
  A.setFromTriplets(t.begin(), t.end());
  IncompleteCholesky ic;
  ic.analyze(A);
  ASSERT_TRUE(ic.factorize(A));
  EXPECT_EQ(ic.shift(), 0.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vec b(n);
  for (Eigen::Index i = 0; i < n; ++i) b[i] = u(rng);
  Vec x(n);
  ic.solve(b, x);
  // Cholesky of a matrix with condition < 10: forward error a few n eps.
  EXPECT_LE((A * x - b).norm(), 10.0 * static_cast<double>(n) * kEps * b.norm());
}

using testing::run_cli;

// `odestudy run ... --integrator baraff-witkin --steps 60 --t-end 1`: a second of the default
// cloth at 60 frames a second, status ok with the default solver (it failed at n = 64 with
// Jacobi CG before).
void expect_frame_rate_run_ok(long n) {
  const auto o = run_cli(fmt::format(
      "run --problem cloth --set n={} --integrator baraff-witkin --steps 60 --t-end 1 --json", n));
  ASSERT_EQ(o.code, 0) << o.err;
  const auto j = nlohmann::json::parse(o.out);
  EXPECT_EQ(j["status"], "ok") << j["message"];
  EXPECT_EQ(j["steps_done"], 60);
  EXPECT_EQ(j["linear_solves"], 60);
  EXPECT_EQ(j["factorizations"], 60);
  EXPECT_EQ(j["solver_fallbacks"], 0);
}

// Gershgorin's bound on Jacobi CG's iterations holds on random symmetric matrices of every
// diagonal dominance: the measured iterations never exceed it, and it is no bound (infinite)
// where a row's off-diagonal sum reaches its diagonal. Its kappa bound holds against the dense
// eigenvalues of diag(A)^-1/2 A diag(A)^-1/2.
TEST(LinearSolvers, JacobiIterationBoundHoldsOnRandomMatrices) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 119);
  const Eigen::Index n = 120;
  for (double dominance : {0.05, 0.3, 0.6, 0.9, 0.99}) {
    SCOPED_TRACE(dominance);
    Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(n, n);
    for (int e = 0; e < 6 * n; ++e) {
      const int i = pick(rng), j = pick(rng);
      if (i == j) continue;
      const double a = u(rng);
      dense(i, j) += a;
      dense(j, i) += a;
    }
    double r = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double off = dense.row(i).cwiseAbs().sum();
      // Diagonals that spread over two orders of magnitude, each row's dominance at most the
      // given one.
      const double diagonal = std::max(off / dominance, std::pow(10.0, 1.0 + u(rng)));
      dense(i, i) = diagonal;
      r = std::max(r, off / diagonal);
    }
    const SpMat A = dense.sparseView();
    const double bound = jacobi_cg_iteration_bound(A, 1e-8);
    ASSERT_TRUE(std::isfinite(bound));
    const Vec d = dense.diagonal();
    const Eigen::MatrixXd scaled = d.cwiseSqrt().cwiseInverse().asDiagonal() * dense *
                                   d.cwiseSqrt().cwiseInverse().asDiagonal();
    const Eigen::VectorXd lambda =
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(scaled).eigenvalues();
    EXPECT_GT(lambda.minCoeff(), 0.0);
    EXPECT_LE(lambda.maxCoeff() / lambda.minCoeff(), (1.0 + r) / (1.0 - r) * (1.0 + 1e-12));
    CgWorkspace w;
    w.resize(n);
    const Vec inverse_diagonal = d.cwiseInverse();
    for (int trial = 0; trial < 5; ++trial) {
      Vec b(n), x(n);
      for (Eigen::Index i = 0; i < n; ++i) b[i] = u(rng);
      const CgResult cg = preconditioned_cg([&](CRef p, VRef out) { out.noalias() = A * p; },
                                            inverse_diagonal, b, x, 1e-8, 100000, w);
      ASSERT_EQ(cg.outcome, CgResult::Outcome::converged);
      EXPECT_LE(static_cast<double>(cg.iterations), bound);
    }
    // A row whose off-diagonal sum exceeds its diagonal: no bound.
    Eigen::MatrixXd weak = dense;
    const double off0 = weak.row(0).cwiseAbs().sum() - weak(0, 0);
    ASSERT_GT(off0, 0.0);
    weak(0, 0) = 0.99 * off0;
    EXPECT_TRUE(std::isinf(jacobi_cg_iteration_bound(weak.sparseView(), 1e-8)));
  }
  Eigen::MatrixXd negative = Eigen::MatrixXd::Identity(3, 3);
  negative(1, 1) = -1.0;
  EXPECT_TRUE(std::isinf(jacobi_cg_iteration_bound(negative.sparseView(), 1e-8)));
}

// auto solves a step by Jacobi CG where the bound says it needs few iterations: on the cloth
// at an explicit method's step size (bench_steps' h at n = 32) every step, bit for bit the
// steps of solver=jacobi; at h = 1/60 none (AutoRunsIcBelowTheCrossover and the mg runs
// compare those bit for bit with the size's solver).
TEST(LinearSolvers, AutoTakesJacobiOnWellConditionedSteps) {
  auto p = make_problem("cloth", {"n=32"});
  const double h = 1.02e-4;
  for (const char* name : {"baraff-witkin", "implicit-euler-cg"}) {
    SCOPED_TRACE(name);
    auto automatic = method(name, {});
    auto jacobi = method(name, {"solver=jacobi"});
    Vec y_auto = p->initial_state(), y_jacobi = y_auto;
    automatic->init(*p, 0.0, y_auto);
    jacobi->init(*p, 0.0, y_jacobi);
    StepStats auto_stats, jacobi_stats;
    for (long k = 0; k < 5; ++k) {
      const double t = static_cast<double>(k) * h;
      ASSERT_EQ(automatic->step(*p, t, h, y_auto, auto_stats), StepStatus::ok);
      ASSERT_EQ(jacobi->step(*p, t, h, y_jacobi, jacobi_stats), StepStatus::ok);
    }
    EXPECT_EQ(y_auto, y_jacobi);
    EXPECT_EQ(auto_stats.linear_iterations, jacobi_stats.linear_iterations);
    EXPECT_EQ(auto_stats.factorizations, 0);
    const auto resolved = automatic->resolved_options();
    ASSERT_EQ(resolved.size(), 2u);
    EXPECT_EQ(resolved[0].second, "mg");
    EXPECT_EQ(resolved[1], (std::pair<std::string, std::string>{"jacobi_steps", "5"}));
  }
  auto frame = method("baraff-witkin", {});
  Vec y = p->initial_state();
  frame->init(*p, 0.0, y);
  StepStats stats;
  ASSERT_EQ(frame->step(*p, 0.0, kFrame, y, stats), StepStatus::ok);
  EXPECT_EQ(frame->resolved_options()[1].second, "0");
}

// The run JSON names the solver auto resolved to (the cloth of n x n particles: ic below
// 3 x 32^2 unknowns, mg from there; a body: ic), and the solver asked for by name.
TEST(LinearSolvers, CliRecordsTheSolverAutoChose) {
  const auto solver_of = [](const std::string& args) {
    const auto o = run_cli("run " + args + " --steps 1 --t-end 0.01 --json");
    EXPECT_EQ(o.code, 0) << o.err;
    return nlohmann::json::parse(o.out)["resolved_options"];
  };
  EXPECT_EQ(solver_of("--problem cloth --set n=31 --integrator baraff-witkin")["solver"], "ic");
  EXPECT_EQ(solver_of("--problem cloth --set n=32 --integrator baraff-witkin")["solver"], "mg");
  EXPECT_EQ(solver_of("--problem cloth --set n=32 --integrator implicit-euler-cg")["solver"], "mg");
  EXPECT_EQ(solver_of("--problem cloth --set n=32 --integrator baraff-witkin --opt "
                      "solver=cholmod")["solver"],
            "cholmod");
  EXPECT_EQ(solver_of("--problem softbody --set spacing=0.12 --integrator baraff-witkin")["solver"],
            "ic");
  // A method that chooses nothing records an empty object.
  const nlohmann::json none = solver_of("--problem cloth --set n=8 --integrator rk4");
  EXPECT_TRUE(none.is_object());
  EXPECT_TRUE(none.empty());
}

TEST(LinearSolvers, CliFrameRateClothRunsOk) {
  expect_frame_rate_run_ok(32);
}
TEST(LinearSolvers, CliFrameRateClothRunsOkAtN64Slow) {
  expect_frame_rate_run_ok(64);
}
TEST(LinearSolvers, CliFrameRateClothRunsOkAtN128Slow) {
  expect_frame_rate_run_ok(128);
}

TEST(LinearSolvers, CliRejectsAnUnknownSolverAndMatrixFreeFactorization) {
  auto o = run_cli("run --problem cloth --integrator baraff-witkin --steps 1 --opt solver=lu");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("solver"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("factor-pcg"), std::string::npos) << o.err;
  EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1) << o.err;
  o = run_cli(
      "run --problem cloth --integrator baraff-witkin --steps 1 --opt solver=ic --opt "
      "matrix_free=true");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("matrix_free=true needs solver=jacobi"), std::string::npos) << o.err;
  // Without a solver named, matrix_free=true selects the CG.
  o = run_cli(
      "run --problem cloth --integrator baraff-witkin --steps 2 --t-end 0.01 --opt "
      "matrix_free=true --json");
  ASSERT_EQ(o.code, 0) << o.err;
  const auto j = nlohmann::json::parse(o.out);
  EXPECT_GT(j["linear_iterations"].get<long>(), 0);
  EXPECT_EQ(j["factorizations"], 0);
}

// A cloth far beyond the machine's memory is refused from its parameters, before anything of
// its size is allocated: quickly, with exit 2 and the estimate.
TEST(LinearSolvers, CliRefusesASizeBeyondTheMachinesMemory) {
  const auto start = std::chrono::steady_clock::now();
  const auto o = run_cli(
      "run --problem cloth --set n=20000 --integrator baraff-witkin --steps 60 --t-end 1 --json");
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(o.code, 2) << o.err;
  EXPECT_TRUE(o.out.empty());
  EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1) << o.err;
  EXPECT_NE(o.err.find("an estimated"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("4e+08 particles"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("MemAvailable"), std::string::npos) << o.err;
  // Building the 4e8 particles alone would take minutes and tens of GB.
  EXPECT_LT(seconds, 5.0);
}

// The estimate of a run that fits is in its JSON, and the factor's share bounds what CHOLMOD's
// symbolic analysis finds (kFactorFill is fitted above it), by less than a factor 2.
TEST(LinearSolvers, FactorEstimateBoundsTheSymbolicAnalysis) {
  for (long n : {16, 32, 64}) {
    SCOPED_TRACE(n);
    auto p = make_problem("cloth", {fmt::format("n={}", n)});
    const MechanicalSystem& m = *p->mechanical();
    const Vec y = p->initial_state();
    Vec x(m.dofs()), v(m.dofs());
    m.split(y, x, v);
    SpMat K, D;
    m.force_jacobians(0.0, x, v, &K, &D, Stiffness::spring_definite);
    SpMat A = K + D;
    A.makeCompressed();
    SparseCholesky cholesky;
    cholesky.analyze(A);
    const double particles = static_cast<double>(n * n);
    const double estimate = kFactorFill * 3.0 * particles * std::log2(particles);
    EXPECT_GE(estimate, cholesky.factor_entries());
    EXPECT_LE(estimate, 2.0 * cholesky.factor_entries());
    // The pattern's entries as the size estimate counts them.
    const NetworkSize size = find_problem("cloth")->size(p->parameters());
    EXPECT_EQ(size.particles, particles);
    EXPECT_EQ(size.jacobian_entries(), static_cast<double>(A.nonZeros()));
  }
}

}  // namespace
}  // namespace odestudy
