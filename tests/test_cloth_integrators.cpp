// The cloth integrators: implicit-euler-cg, baraff-witkin (the shared CG machinery of
// integrators/linearized_implicit.hpp) and verlet-constrained, on the cloth problem.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/IterativeLinearSolvers>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <tuple>

#include "odestudy/integrators/linearized_implicit.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/cloth/cloth.hpp"

namespace odestudy {

const IntegratorEntry& implicit_euler_cg_entry();
const IntegratorEntry& baraff_witkin_entry();
const IntegratorEntry& verlet_constrained_entry();

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

std::unique_ptr<Cloth> make_cloth(const std::vector<std::string>& assignments) {
  Parameters p(cloth_entry().parameters);
  for (const auto& a : assignments) {
    auto [key, value] = split_assignment(a);
    p.set(key, value);
  }
  return std::make_unique<Cloth>(p);
}

std::unique_ptr<Integrator> make_method(const IntegratorEntry& e,
                                        const std::vector<std::string>& assignments = {}) {
  Parameters o(e.options);
  for (const auto& a : assignments) {
    auto [key, value] = split_assignment(a);
    o.set(key, value);
  }
  return e.make(o);
}

Vec uniform(Eigen::Index size, double scale, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vec r(size);
  for (Eigen::Index i = 0; i < size; ++i) r[i] = scale * u(rng);
  return r;
}

struct Trajectory {
  Vec y;
  StepStatus status = StepStatus::ok;
  long steps = 0;  // steps that succeeded
  StepStats stats;
};

// The fixed-step loop t_k = t0 + k h; observe(k, y_k) after every successful step.
Trajectory run(Integrator& method, const Problem& p, const Vec& y0, double h, long steps,
               const std::function<void(long, const Vec&)>& observe = {}) {
  Trajectory r;
  r.y = y0;
  method.init(p, 0.0, y0);
  for (long k = 0; k < steps; ++k) {
    r.status = method.step(p, static_cast<double>(k) * h, h, r.y, r.stats);
    if (r.status != StepStatus::ok) return r;
    r.steps = k + 1;
    if (observe) observe(k + 1, r.y);
  }
  return r;
}

// The state of a cloth: positions and velocities.
Vec state(const Vec& x, const Vec& v) {
  Vec y(x.size() + v.size());
  y << x, v;
  return y;
}

// A = M - h^2 K (definite K) of a deformed cloth, SPD, and a right-hand side.
struct SpdSystem {
  SpMat A;
  Vec b;
  Vec inverse_diagonal;
  SpdSystem() {
    auto c = make_cloth({"n=5", "pinned=none"});
    std::mt19937 rng(1);
    const Vec x = c->rest_positions() + uniform(c->dofs(), 0.2 * c->spacing(), rng);
    const Vec v = Vec::Zero(c->dofs());
    SpMat K;
    c->force_jacobians(0.0, x, v, &K, nullptr, Stiffness::spring_definite);
    SpMat M(c->dofs(), c->dofs());
    M.setIdentity();
    M *= c->particle_mass();
    const double h = 5e-3;
    A = M - h * h * K;
    b = uniform(c->dofs(), 1.0, rng);
    inverse_diagonal = A.diagonal().cwiseInverse();
  }
};

TEST(ClothCg, ReproducesEigensConjugateGradient) {
  const SpdSystem s;
  CgWorkspace w;
  w.resize(s.b.size());
  Vec x(s.b.size());
  const CgResult mine = preconditioned_cg([&](CRef p, VRef out) { out.noalias() = s.A * p; },
                                          s.inverse_diagonal, s.b, x, 1e-10, 1000, w);
  ASSERT_EQ(mine.outcome, CgResult::Outcome::converged);
  Eigen::ConjugateGradient<SpMat, Eigen::Lower | Eigen::Upper> eigen;
  eigen.setTolerance(1e-10);
  eigen.setMaxIterations(1000);
  eigen.compute(s.A);
  const Vec x_eigen = eigen.solve(s.b);
  ASSERT_EQ(eigen.info(), Eigen::Success);
  // Eigen counts the products with A except the last one; the recurrences are the same.
  EXPECT_NEAR(static_cast<double>(mine.iterations), static_cast<double>(eigen.iterations() + 1),
              1.0);
  EXPECT_GT(mine.iterations, 5) << "the system must need real iterations";
  EXPECT_LE((x - x_eigen).norm(), 1e-9 * x.norm());
  EXPECT_LE((s.b - s.A * x).norm(), 1.01e-10 * s.b.norm());
  EXPECT_LE(mine.relative_residual, 1e-10);
}

TEST(ClothCg, StopsAtNonPositiveCurvature) {
  Eigen::MatrixXd indefinite(2, 2);  // eigenvalues 3 and -1
  indefinite << 1, 2, 2, 1;
  CgWorkspace w;
  w.resize(2);
  Vec x = Vec::Zero(2);
  const Vec b = Vec::Unit(2, 0);
  const Vec ones = Vec::Ones(2);
  const CgResult r =
      preconditioned_cg([&](CRef p, VRef out) { out = indefinite * p; }, ones, b, x, 1e-12, 100, w);
  // p0 = b, p0.A p0 = 1 > 0; then p1 = (4, -2) with p1.A p1 = -12.
  EXPECT_EQ(r.outcome, CgResult::Outcome::not_positive_definite);
  EXPECT_EQ(r.iterations, 2);
  EXPECT_EQ(r.curvature, -12.0);

  Eigen::MatrixXd spd(2, 2);
  spd << 2, 1, 1, 2;
  const CgResult ok =
      preconditioned_cg([&](CRef p, VRef out) { out = spd * p; }, ones, b, x, 1e-12, 100, w);
  EXPECT_EQ(ok.outcome, CgResult::Outcome::converged);
  EXPECT_LE(ok.iterations, 2) << "CG ends in at most n steps";
  EXPECT_LE((spd * x - b).norm(), 1e-12);
}

TEST(ClothCg, ReportsTheIterationCap) {
  const SpdSystem s;
  CgWorkspace w;
  w.resize(s.b.size());
  Vec x(s.b.size());
  const CgResult r = preconditioned_cg([&](CRef p, VRef out) { out.noalias() = s.A * p; },
                                       s.inverse_diagonal, s.b, x, 1e-14, 3, w);
  EXPECT_EQ(r.outcome, CgResult::Outcome::max_iterations);
  EXPECT_EQ(r.iterations, 3);
  EXPECT_GT(r.relative_residual, 1e-14);
}

// A first-order problem, and a mechanical one with neither force Jacobians nor constraints.
class Decay final : public Problem {
 public:
  Decay() : Problem(Parameters{}) {}
  std::string_view name() const override { return "decay"; }
  Vec initial_state() const override { return Vec::Ones(1); }
  double default_t_end() const override { return 1.0; }

 protected:
  void eval_rhs(double, CRef y, VRef dydt) const override { dydt = -y; }
};

class FreeParticle final : public MechanicalProblem {
 public:
  FreeParticle() : MechanicalProblem(Parameters{}) {}
  std::string_view name() const override { return "free-particle"; }
  Vec initial_state() const override { return Vec::Zero(2); }
  double default_t_end() const override { return 1.0; }
  Eigen::Index dofs() const override { return 1; }
  const Vec& inverse_mass() const override { return inverse_mass_; }
  bool velocity_dependent() const override { return false; }

 protected:
  void eval_force(double, CRef, CRef, VRef f) const override { f.setZero(); }

 private:
  Vec inverse_mass_ = Vec::Ones(1);
};

TEST(ClothIntegrators, RefuseProblemsWithoutWhatTheyNeed) {
  const Decay decay;
  const FreeParticle particle;
  auto cloth = make_cloth({"n=3"});
  for (const IntegratorEntry* e :
       {&implicit_euler_cg_entry(), &baraff_witkin_entry(), &verlet_constrained_entry()}) {
    auto m = make_method(*e);
    EXPECT_EQ(m->info().name, e->info.name);
    const auto first_order = m->not_applicable(decay);
    ASSERT_TRUE(first_order.has_value()) << e->info.name;
    EXPECT_NE(first_order->find("decay"), std::string::npos) << *first_order;
    const auto no_structure = m->not_applicable(particle);
    ASSERT_TRUE(no_structure.has_value()) << e->info.name;
    EXPECT_NE(
        no_structure->find(e->info.name == "verlet-constrained" ? "constraints" : "stiffness"),
        std::string::npos)
        << *no_structure;
    EXPECT_FALSE(m->not_applicable(*cloth).has_value()) << e->info.name;
  }
}

// Translation invariance: 1^T K = 1^T D = 0 per component, so the linearized step changes the
// total momentum by -1^T r, r the CG residual; CG without a preconditioner keeps r orthogonal
// to the translations (they are eigenvectors of A = m I - h D - h^2 K), so the momentum is
// kept to rounding. The link projection moves the two ends of a link by equal and opposite
// amounts (equal masses), so verlet-constrained keeps it with rigid links too.
// Rounding bound: per step the sums over N particles of m v and of the impulses h f (each a
// sum of spring contributions, at most 12 per particle) and the CG recurrences (one rounding
// of each update per iteration) err by at most (N + 12 + iterations) eps times the momentum
// scale S = sum |m v| + h sum |f_spring|; the test allows 4 times that with 100 iterations a
// step (checked on average), summed over the steps.
TEST(ClothIntegrators, ConserveMomentumOnAFreeCloth) {
  auto c = make_cloth({"n=5", "pinned=none", "g=0", "kd=1"});
  const Eigen::Index n = c->dofs();
  std::mt19937 rng(53);
  const Vec v0 = Vec3(0.3, -0.2, 0.1).replicate(25, 1) + uniform(n, 0.5, rng);
  const Vec y0 = state(c->rest_positions(), v0);
  const Vec P0 = *c->momentum(y0);
  const double h = 5e-4;
  auto momentum_scale = [&](const Vec& y) {
    double scale = c->particle_mass() * y.tail(n).cwiseAbs().sum();
    for (const NetworkSpring& s : c->springs())
      scale += 2.0 * h *
               spring_force(s.spring, y.segment<3>(3 * s.i), y.segment<3>(3 * s.j),
                            y.segment<3>(n + 3 * s.i), y.segment<3>(n + 3 * s.j))
                   .cwiseAbs()
                   .sum();
    return scale;
  };
  const std::vector<std::pair<const IntegratorEntry*, std::vector<std::string>>> methods = {
      {&implicit_euler_cg_entry(), {"preconditioner=none"}},
      {&baraff_witkin_entry(), {"preconditioner=none"}},
      {&baraff_witkin_entry(), {"preconditioner=none", "matrix_free=true"}},
      {&verlet_constrained_entry(), {}},
      {&verlet_constrained_entry(), {"links=rigid"}},
  };
  for (const auto& [entry, options] : methods) {
    auto m = make_method(*entry, options);
    double allowed = 0.0, worst = 0.0;
    Vec previous = y0;
    const Trajectory r = run(*m, *c, y0, h, 40, [&](long, const Vec& y) {
      allowed += 4.0 * (25 + 12 + 100) * kEps * momentum_scale(previous);
      worst = std::max(worst, (*c->momentum(y) - P0).cwiseAbs().maxCoeff());
      previous = y;
    });
    ASSERT_EQ(r.status, StepStatus::ok) << entry->info.name << " " << r.stats.message;
    EXPECT_LE(r.stats.linear_iterations, 100 * 40) << "the bound assumes <= 100 CG iterations";
    EXPECT_LE(worst, allowed) << entry->info.name << (options.empty() ? "" : " " + options[0]);
    EXPECT_GT((r.y - y0).tail(n).norm(), 1e-3) << "the cloth must actually deform";
  }
}

// With the default Jacobi preconditioner the residual r may carry momentum: the step changes
// it by -1^T r per component, |1^T r| <= sqrt(N) |r| <= sqrt(N) cg_tol |b|, b = h (f + h K v).
TEST(ClothIntegrators, JacobiCgKeepsMomentumToItsTolerance) {
  auto c = make_cloth({"n=5", "pinned=none", "g=0", "kd=1"});
  const Eigen::Index n = c->dofs();
  std::mt19937 rng(59);
  const Vec y0 = state(c->rest_positions(), uniform(n, 0.5, rng));
  const Vec P0 = *c->momentum(y0);
  const double h = 5e-4;
  for (const IntegratorEntry* entry : {&implicit_euler_cg_entry(), &baraff_witkin_entry()}) {
    auto m = make_method(*entry, {"cg_tol=1e-8"});
    double allowed = 0.0, worst = 0.0;
    Vec previous = y0, f(n), kv(n);
    run(*m, *c, y0, h, 40, [&](long, const Vec& y) {
      const auto x = previous.head(n), v = previous.tail(n);
      c->force(0.0, x, v, f);
      c->apply_stiffness(0.0, x, v, Stiffness::spring_definite, v, kv);
      allowed += 1.01 * std::sqrt(25.0) * 1e-8 * (h * (f + h * kv)).norm();
      worst = std::max(worst, (*c->momentum(y) - P0).cwiseAbs().maxCoeff());
      previous = y;
    });
    EXPECT_LE(worst, allowed) << entry->info.name;
  }
}

TEST(ClothIntegrators, PinnedParticlesDoNotMove) {
  for (const char* pinned : {"pinned=corners", "pinned=edge"}) {
    auto c = make_cloth({"n=6", pinned});
    const Vec y0 = c->initial_state();
    const Eigen::Index n = c->dofs();
    const std::vector<std::pair<const IntegratorEntry*, std::vector<std::string>>> methods = {
        {&implicit_euler_cg_entry(), {}},
        {&implicit_euler_cg_entry(), {"matrix_free=true"}},
        {&baraff_witkin_entry(), {}},
        {&verlet_constrained_entry(), {}},
        {&verlet_constrained_entry(), {"links=rigid"}},
    };
    for (const auto& [entry, options] : methods) {
      auto m = make_method(*entry, options);
      long moved_steps = 0;
      const Trajectory r = run(*m, *c, y0, 5e-4, 60, [&](long, const Vec& y) {
        bool all_fixed = true;
        for (Eigen::Index p : c->pinned())
          all_fixed = all_fixed && y.segment<3>(3 * p) == y0.segment<3>(3 * p) &&
                      y.segment<3>(n + 3 * p).isZero(0.0);
        moved_steps += all_fixed ? 0 : 1;
      });
      ASSERT_EQ(r.status, StepStatus::ok) << entry->info.name << " " << r.stats.message;
      EXPECT_EQ(moved_steps, 0) << entry->info.name << " " << pinned;
      EXPECT_LT(r.y.head(n).minCoeff(), -1e-3) << "the free particles fall";
    }
  }
}

// A cloth compressed to half its size has springs whose transverse stiffness is negative:
// with definite=false and a large h, M - h^2 K is indefinite. The assembled solver sees a
// negative diagonal entry, matrix-free CG meets p^T A p <= 0; both report linear_solve_failed
// and leave y alone. With definite=true the same step is an SPD solve and succeeds.
TEST(ClothIntegrators, IndefiniteSystemIsReportedNotSolved) {
  auto c = make_cloth({"n=6", "pinned=none", "g=0"});
  std::mt19937 rng(61);
  const Eigen::Index n = c->dofs();
  const Vec y0 =
      state(0.5 * c->rest_positions() + uniform(n, 0.05 * c->spacing(), rng), uniform(n, 0.5, rng));
  const double h = 0.05;
  for (const IntegratorEntry* entry : {&implicit_euler_cg_entry(), &baraff_witkin_entry()}) {
    for (const char* storage : {"matrix_free=false", "matrix_free=true"}) {
      auto indefinite = make_method(*entry, {"definite=false", storage});
      indefinite->init(*c, 0.0, y0);
      Vec y = y0;
      StepStats stats;
      EXPECT_EQ(indefinite->step(*c, 0.0, h, y, stats), StepStatus::linear_solve_failed)
          << entry->info.name << " " << storage;
      EXPECT_EQ(y, y0) << "a failed step leaves the state alone";
      EXPECT_NE(stats.message.find("not positive definite"), std::string::npos) << stats.message;
      if (std::string(storage) == "matrix_free=true") {
        EXPECT_NE(stats.message.find("p^T A p"), std::string::npos) << stats.message;
        EXPECT_GE(stats.linear_iterations, 1);
        EXPECT_EQ(stats.linear_solves, 1);
      }

      auto definite = make_method(*entry, {"definite=true", storage});
      definite->init(*c, 0.0, y0);
      StepStats ok_stats;
      EXPECT_EQ(definite->step(*c, 0.0, h, y, ok_stats), StepStatus::ok) << ok_stats.message;
      EXPECT_TRUE(y.allFinite());
      EXPECT_LE(ok_stats.last_residual, 1e-8);
    }
  }
}

// One step of each method against a dense solve of its own equation on the free DOFs:
//   implicit-euler-cg  (M - h^2 K) dv = h (f + h K v)
//   baraff-witkin      (M - h D - h^2 K) dv = h (f + h K v)
// then v+ = v + dv, x+ = x + h v+; K = spring_definite, pinned DOFs fixed.
TEST(ClothIntegrators, EachStepSolvesItsOwnEquation) {
  auto c = make_cloth({"n=4", "pinned=corners", "kd=5"});
  std::mt19937 rng(71);
  const Eigen::Index n = c->dofs();
  Vec x = c->rest_positions() + uniform(n, 0.1 * c->spacing(), rng);
  Vec v = uniform(n, 0.5, rng);
  for (Eigen::Index p : c->pinned()) {
    x.segment<3>(3 * p) = c->rest_positions().segment<3>(3 * p);
    v.segment<3>(3 * p).setZero();
  }
  const Vec y0 = state(x, v);
  const double h = 2e-3;
  Vec f(n);
  c->force(0.0, x, v, f);
  SpMat K, D;
  c->force_jacobians(0.0, x, v, &K, &D, Stiffness::spring_definite);
  std::vector<Eigen::Index> free;
  for (Eigen::Index i = 0; i < n; ++i)
    if (c->inverse_mass()[i] > 0.0) free.push_back(i);
  const auto nf = static_cast<Eigen::Index>(free.size());
  const Eigen::MatrixXd Kd(K), Dd(D);
  const Vec b_full = h * (f + h * (K * v));
  for (const auto& [entry, damping] :
       {std::pair{&implicit_euler_cg_entry(), 0.0}, std::pair{&baraff_witkin_entry(), 1.0}}) {
    Eigen::MatrixXd A(nf, nf);
    Vec b(nf);
    for (Eigen::Index a = 0; a < nf; ++a) {
      b[a] = b_full[free[a]];
      for (Eigen::Index col = 0; col < nf; ++col)
        A(a, col) = (a == col ? c->particle_mass() : 0.0) - damping * h * Dd(free[a], free[col]) -
                    h * h * Kd(free[a], free[col]);
    }
    const Vec dv = A.ldlt().solve(b);
    Vec v_next = v;
    for (Eigen::Index a = 0; a < nf; ++a) v_next[free[a]] += dv[a];
    const Vec expected = state(x + h * v_next, v_next);
    const Trajectory step = run(*make_method(*entry, {"cg_tol=1e-13"}), *c, y0, h, 1);
    ASSERT_EQ(step.status, StepStatus::ok);
    EXPECT_LE((step.y - expected).norm(), 1e-10 * (expected - y0).norm()) << entry->info.name;
  }
}

// Dampers 50 times the default: their rate (~10 kd / m = 8e3 /s here) times h = 1e-3 is far
// beyond the explicit limit of 2, so implicit-euler-cg, explicit in the dampers, blows up,
// while baraff-witkin (implicit dampers, A SPD) stays bounded.
TEST(ClothIntegrators, BaraffWitkinIsStableWithDampersTooStiffForImplicitEuler) {
  auto c = make_cloth({"n=4", "kd=50"});
  std::mt19937 rng(73);
  Vec y0 = c->initial_state();
  y0.tail(c->dofs()) = uniform(c->dofs(), 0.1, rng);
  for (Eigen::Index p : c->pinned()) y0.segment<3>(c->dofs() + 3 * p).setZero();
  const Trajectory bw = run(*make_method(baraff_witkin_entry()), *c, y0, 1e-3, 200);
  ASSERT_EQ(bw.status, StepStatus::ok) << bw.stats.message;
  EXPECT_LT(bw.y.tail(c->dofs()).cwiseAbs().maxCoeff(), 10.0);
  const Trajectory ie = run(*make_method(implicit_euler_cg_entry()), *c, y0, 1e-3, 200);
  EXPECT_TRUE(ie.status != StepStatus::ok || ie.y.tail(c->dofs()).cwiseAbs().maxCoeff() > 1e6)
      << "explicit dampers at h c >> 2 must not stay bounded";
}

TEST(ClothIntegrators, MatrixFreeStepEqualsAssembledStep) {
  auto c = make_cloth({"n=5", "pinned=corners"});
  std::mt19937 rng(67);
  const Eigen::Index n = c->dofs();
  const Vec y0 =
      state(c->rest_positions() + uniform(n, 0.1 * c->spacing(), rng), uniform(n, 0.5, rng));
  for (const IntegratorEntry* entry : {&implicit_euler_cg_entry(), &baraff_witkin_entry()}) {
    // Without a preconditioner both solve the same system by the same iteration.
    const Trajectory assembled =
        run(*make_method(*entry, {"preconditioner=none", "cg_tol=1e-13"}), *c, y0, 2e-3, 1);
    const Trajectory matrix_free =
        run(*make_method(*entry, {"preconditioner=none", "cg_tol=1e-13", "matrix_free=true"}), *c,
            y0, 2e-3, 1);
    ASSERT_EQ(assembled.status, StepStatus::ok);
    ASSERT_EQ(matrix_free.status, StepStatus::ok);
    EXPECT_LE((assembled.y - matrix_free.y).norm(), 1e-11 * (assembled.y - y0).norm())
        << entry->info.name;
  }
}

TEST(ClothIntegrators, CountEvaluationsAndSolves) {
  auto c = make_cloth({"n=4"});
  const Vec y0 = c->initial_state();
  struct Expect {
    const IntegratorEntry* entry;
    std::vector<std::string> options;
    long jacobians_per_step;
  };
  for (const Expect& e : std::vector<Expect>{{&implicit_euler_cg_entry(), {"solver=jacobi"}, 1},
                                             {&implicit_euler_cg_entry(), {"matrix_free=true"}, 0},
                                             {&baraff_witkin_entry(), {"solver=jacobi"}, 1},
                                             {&baraff_witkin_entry(), {"matrix_free=true"}, 1},
                                             {&verlet_constrained_entry(), {}, 0}}) {
    auto m = make_method(*e.entry, e.options);
    m->init(*c, 0.0, y0);
    c->reset_counters();
    Vec y = y0;
    StepStats stats;
    for (int k = 0; k < 10; ++k) ASSERT_EQ(m->step(*c, k * 1e-3, 1e-3, y, stats), StepStatus::ok);
    EXPECT_EQ(c->counters().rhs, 10) << e.entry->info.name;
    EXPECT_EQ(c->counters().jacobian, 10 * e.jacobians_per_step) << e.entry->info.name;
    const bool linear = e.entry != &verlet_constrained_entry();
    EXPECT_EQ(stats.linear_solves, linear ? 10 : 0);
    EXPECT_EQ(stats.linear_iterations > 0, linear);
    EXPECT_EQ(stats.constraint_iterations, linear ? 0 : 40);
  }
}

// Stormer-Verlet's energy error is O(h^2): halving h divides it by 4 (order within 0.15:
// a ratio in [2^1.85, 2^2.15]). The run keeps every link below 5 % strain, so the max-stretch
// projection (10 %) never acts.
TEST(ClothIntegrators, VerletEnergyErrorFallsWithTheSquareOfTheStep) {
  auto c = make_cloth({"n=6", "kd=0"});
  const Vec y0 = c->initial_state();
  const double e0 = *c->energy(y0);
  double errors[2];
  const double steps[2] = {2e-4, 1e-4};
  for (int k = 0; k < 2; ++k) {
    auto m = make_method(verlet_constrained_entry());
    double worst = 0.0, strain = 0.0;
    const Trajectory r =
        run(*m, *c, y0, steps[k], std::lround(0.1 / steps[k]), [&](long, const Vec& y) {
          worst = std::max(worst, std::abs(*c->energy(y) - e0));
          for (const NetworkSpring& s : c->springs())
            if (s.group == static_cast<int>(SpringType::structural))
              strain = std::max(
                  strain,
                  (y.segment<3>(3 * s.j) - y.segment<3>(3 * s.i)).norm() / s.spring.l0 - 1.0);
        });
    ASSERT_EQ(r.status, StepStatus::ok);
    EXPECT_LT(strain, 0.05);
    errors[k] = worst;
  }
  EXPECT_GT(errors[0], 1e-9) << "the error must be measurable";
  EXPECT_GT(errors[0] / errors[1], std::pow(2.0, 1.85));
  EXPECT_LT(errors[0] / errors[1], std::pow(2.0, 2.15));
}

// Self-convergence at T = 0.02 s: e(h) = |y_h(T) - y_{h/2}(T)| ~ C h^p; the least-squares slope
// of log e against log h must be within 0.15 of the declared order.
TEST(ClothIntegrators, ObservedOrdersOnASmoothRun) {
  auto c = make_cloth({"n=4"});
  const Vec y0 = c->initial_state();
  const std::vector<std::tuple<const IntegratorEntry*, std::vector<std::string>, int>> methods = {
      {&implicit_euler_cg_entry(), {"cg_tol=1e-13"}, 1},
      {&baraff_witkin_entry(), {"cg_tol=1e-13"}, 1},
      {&verlet_constrained_entry(), {}, 2},
  };
  for (const auto& [entry, options, order] : methods) {
    auto m = make_method(*entry, options);
    EXPECT_EQ(m->expected_order(*c), order);
    std::vector<double> log_h, log_e;
    for (double h : {2e-4, 1e-4, 5e-5, 2.5e-5}) {
      const Trajectory coarse = run(*m, *c, y0, h, std::lround(0.02 / h));
      const Trajectory fine = run(*m, *c, y0, h / 2, std::lround(0.04 / h));
      ASSERT_EQ(coarse.status, StepStatus::ok);
      ASSERT_EQ(fine.status, StepStatus::ok);
      log_h.push_back(std::log(h));
      log_e.push_back(std::log((coarse.y - fine.y).norm()));
    }
    const Eigen::Map<const Vec> lh(log_h.data(), 4), le(log_e.data(), 4);
    const Vec dh = lh.array() - lh.mean();
    const double slope = dh.dot(le) / dh.squaredNorm();
    EXPECT_NEAR(slope, order, 0.15) << entry->info.name;
  }
}

// A free cloth dropped 0.1 m onto a sphere of radius 0.25 (k_contact = 1e4 N/m). If all the
// kinetic energy of the whole cloth at impact, M v^2 / 2 with v^2 = 2 g 0.1, went into one
// particle's contact spring, k d^2 / 2, the depth would be d = v sqrt(M / k) = 0.014 m, 5.6 % of
// the radius; the penalty must keep the deepest penetration below that at h = 1e-3.
TEST(ClothIntegrators, PenaltyContactKeepsThePenetrationSmall) {
  auto c =
      make_cloth({"n=8", "pinned=none", "obstacle=sphere", "sphere_z=-0.35", "sphere_radius=0.25"});
  const Vec y0 = c->initial_state();
  const double bound = std::sqrt(2.0 * 9.81 * 0.1) * std::sqrt(1.0 / 1e4);
  for (const IntegratorEntry* entry : {&implicit_euler_cg_entry(), &baraff_witkin_entry()}) {
    auto m = make_method(*entry);
    double deepest = 0.0;
    Penetration pen;
    const Trajectory r = run(*m, *c, y0, 1e-3, 400, [&](long, const Vec& y) {
      for (Eigen::Index p = 0; p < 64; ++p)
        if (c->obstacle().penetrates(y.segment<3>(3 * p), pen))
          deepest = std::max(deepest, pen.depth);
    });
    ASSERT_EQ(r.status, StepStatus::ok) << r.stats.message;
    EXPECT_GT(deepest, 0.0) << "the cloth must reach the sphere";
    EXPECT_LT(deepest, bound) << entry->info.name;
  }
}

// With verlet-constrained the projection ends every step with the obstacle: no particle is
// left inside (up to the rounding of putting it on the surface).
TEST(ClothIntegrators, VerletProjectionKeepsParticlesOutsideTheSphere) {
  auto c = make_cloth({"n=8", "pinned=none", "obstacle=sphere", "sphere_z=-0.35",
                       "sphere_radius=0.25", "k_contact=0"});
  const Vec y0 = c->initial_state();
  auto m = make_method(verlet_constrained_entry());
  double deepest = 0.0;
  long touching = 0;
  Penetration pen;
  const Trajectory r = run(*m, *c, y0, 5e-4, 800, [&](long, const Vec& y) {
    for (Eigen::Index p = 0; p < 64; ++p) {
      const double distance = (y.segment<3>(3 * p) - c->obstacle().center()).norm();
      touching += distance < 0.25 * (1.0 + 1e-9);
      if (c->obstacle().penetrates(y.segment<3>(3 * p), pen))
        deepest = std::max(deepest, pen.depth);
    }
  });
  ASSERT_EQ(r.status, StepStatus::ok);
  EXPECT_GT(touching, 0) << "the cloth must reach the sphere";
  EXPECT_LE(deepest, 4.0 * kEps * 0.25);
}

// The recurrence continues only on the state and step it produced; otherwise it restarts, and
// then gives exactly what a fresh start from that state gives.
TEST(ClothIntegrators, VerletRestartsAfterADiscontinuity) {
  auto c = make_cloth({"n=4"});
  const Vec y0 = c->initial_state();
  const double h = 5e-4;
  auto m = make_method(verlet_constrained_entry());
  const Trajectory five = run(*m, *c, y0, h, 5);
  StepStats stats;

  Vec continued = five.y;  // same values, another vector: continues
  ASSERT_EQ(m->step(*c, 5 * h, h, continued, stats), StepStatus::ok);
  auto fresh = make_method(verlet_constrained_entry());
  const Trajectory restarted = run(*fresh, *c, five.y, h, 1);
  EXPECT_NE(continued, restarted.y) << "continuing uses x_{k-1}, not the Taylor start";
  const Trajectory six = run(*make_method(verlet_constrained_entry()), *c, y0, h, 6);
  EXPECT_EQ(continued, six.y);

  Vec changed = continued;  // a state the method did not produce: restart
  changed[3 * 5 + 2] += 1e-6;
  const Trajectory from_changed = run(*make_method(verlet_constrained_entry()), *c, changed, h, 1);
  ASSERT_EQ(m->step(*c, 6 * h, h, changed, stats), StepStatus::ok);
  EXPECT_EQ(changed, from_changed.y);

  Vec same = changed;  // the step it produced, but a different h: restart
  const Trajectory half = run(*make_method(verlet_constrained_entry()), *c, same, h / 2, 1);
  ASSERT_EQ(m->step(*c, 7 * h, h / 2, same, stats), StepStatus::ok);
  EXPECT_EQ(same, half.y);
}

}  // namespace
}  // namespace odestudy
