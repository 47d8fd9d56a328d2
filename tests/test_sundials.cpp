// The SUNDIALS and Boost.Odeint adapters and the CVODE reference, on small problems of this
// file with exact solutions or analytic Jacobians:
//   decay       y' = -k y (componentwise, k = 1, 10, 100)       exact y0 exp(-k t)
//   rotation    y' = (-y2, y1)                                  exact (cos t, sin t)
//   logistic    y' = y (1 - y), y0 = 1/10                       exact 1 / (1 + 9 exp(-t))
//   growth      y' = cos(t) y (non-autonomous)                  exact exp(sin t)
//   FPU chain   x_i'' = phi'(x_{i+1} - x_i) - phi'(x_i - x_{i-1}),  phi'(d) = d + beta d^3,
//               fixed ends; sparse analytic Jacobian (or none, to force difference quotients)
//   switching   the rotation plus y3' = -y3 + s(y1), s(u) = exp(-1/u) for u > 0, else 0: its
//               Jacobian's sparsity pattern changes whenever y1 changes sign (KLU must redo
//               its symbolic analysis)
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "odestudy/analysis/fit.hpp"
#include "odestudy/analysis/norms.hpp"
#include "odestudy/analysis/reference.hpp"
#include "odestudy/integrators/sundials/arkode.hpp"
#include "odestudy/integrators/sundials/cvode.hpp"
#ifdef ODESTUDY_HAVE_ODEINT
#include "odestudy/integrators/odeint/odeint_rk4.hpp"
#endif

namespace odestudy {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

using Triplets = std::vector<Eigen::Triplet<double>>;

SpMat from_triplets(Eigen::Index n, const Triplets& entries) {
  SpMat J(n, n);
  J.setFromTriplets(entries.begin(), entries.end());
  return J;
}

// ---------------------------------------------------------------------------------------------
// Test problems

class Decay final : public Problem {
 public:
  Decay() : Problem(Parameters{}), k_(3), y0_(3) {
    k_ << 1.0, 10.0, 100.0;
    y0_ << 1.0, -2.0, 0.5;
  }
  std::string_view name() const override { return "test-decay"; }
  Vec initial_state() const override { return y0_; }
  double default_t_end() const override { return 2.0; }
  bool has_jacobian() const override { return true; }
  std::optional<Vec> exact(double t) const override {
    return Vec(y0_.array() * (-k_.array() * t).exp());
  }

 protected:
  void eval_rhs(double, CRef y, VRef dydt) const override { dydt = -k_.cwiseProduct(y); }
  void eval_jacobian(double, CRef, SpMat& J) const override {
    Triplets e;
    for (Eigen::Index i = 0; i < k_.size(); ++i) e.emplace_back(i, i, -k_[i]);
    J = from_triplets(k_.size(), e);
  }

 private:
  Vec k_, y0_;
};

class Rotation final : public Problem {
 public:
  Rotation() : Problem(Parameters{}) {}
  std::string_view name() const override { return "test-rotation"; }
  Vec initial_state() const override { return Eigen::Vector2d(1.0, 0.0); }
  double default_t_end() const override { return 10.0; }
  bool has_jacobian() const override { return true; }
  std::optional<Vec> exact(double t) const override {
    return Vec(Eigen::Vector2d(std::cos(t), std::sin(t)));
  }

 protected:
  void eval_rhs(double, CRef y, VRef dydt) const override {
    dydt[0] = -y[1];
    dydt[1] = y[0];
  }
  // No diagonal entries: the KLU path must insert them for I - gamma J.
  void eval_jacobian(double, CRef, SpMat& J) const override {
    J = from_triplets(2, {{0, 1, -1.0}, {1, 0, 1.0}});
  }
};

class Logistic final : public Problem {
 public:
  Logistic() : Problem(Parameters{}) {}
  std::string_view name() const override { return "test-logistic"; }
  Vec initial_state() const override { return Vec::Constant(1, 0.1); }
  double default_t_end() const override { return 8.0; }
  bool has_jacobian() const override { return true; }
  std::optional<Vec> exact(double t) const override {
    return Vec::Constant(1, 1.0 / (1.0 + 9.0 * std::exp(-t)));
  }

 protected:
  void eval_rhs(double, CRef y, VRef dydt) const override { dydt[0] = y[0] * (1.0 - y[0]); }
  void eval_jacobian(double, CRef y, SpMat& J) const override {
    J = from_triplets(1, {{0, 0, 1.0 - 2.0 * y[0]}});
  }
};

class Growth final : public Problem {
 public:
  Growth() : Problem(Parameters{}) {}
  std::string_view name() const override { return "test-growth"; }
  Vec initial_state() const override { return Vec::Constant(1, 1.0); }
  double default_t_end() const override { return 4.0; }
  bool has_jacobian() const override { return true; }
  std::optional<Vec> exact(double t) const override {
    return Vec::Constant(1, std::exp(std::sin(t)));
  }

 protected:
  void eval_rhs(double t, CRef y, VRef dydt) const override { dydt[0] = std::cos(t) * y[0]; }
  void eval_jacobian(double t, CRef, SpMat& J) const override {
    J = from_triplets(1, {{0, 0, std::cos(t)}});
  }
};

class FpuChain final : public Problem {
 public:
  FpuChain(int masses, bool with_jacobian)
      : Problem(Parameters{}), n_(masses), with_jacobian_(with_jacobian) {}
  std::string_view name() const override { return "test-fpu-chain"; }
  Vec initial_state() const override {
    Vec y = Vec::Zero(2 * n_);
    for (int i = 0; i < n_; ++i) y[i] = 0.5 * std::sin(std::numbers::pi * (i + 1) / (n_ + 1));
    return y;
  }
  double default_t_end() const override { return 10.0; }
  bool has_jacobian() const override { return with_jacobian_; }

 protected:
  // Displacement of mass i, with the fixed walls x_{-1} = x_n = 0.
  double x(CRef y, int i) const { return i < 0 || i >= n_ ? 0.0 : y[i]; }
  static double phi1(double d) { return d + kBeta * d * d * d; }      // phi'(d)
  static double phi2(double d) { return 1.0 + 3.0 * kBeta * d * d; }  // phi''(d)

  void eval_rhs(double, CRef y, VRef dydt) const override {
    for (int i = 0; i < n_; ++i) {
      dydt[i] = y[n_ + i];
      dydt[n_ + i] = phi1(x(y, i + 1) - x(y, i)) - phi1(x(y, i) - x(y, i - 1));
    }
  }
  // J = [[0, I], [K, 0]], K tridiagonal.
  void eval_jacobian(double, CRef y, SpMat& J) const override {
    Triplets e;
    for (int i = 0; i < n_; ++i) {
      const double right = phi2(x(y, i + 1) - x(y, i));
      const double left = phi2(x(y, i) - x(y, i - 1));
      e.emplace_back(i, n_ + i, 1.0);
      e.emplace_back(n_ + i, i, -right - left);
      if (i + 1 < n_) e.emplace_back(n_ + i, i + 1, right);
      if (i > 0) e.emplace_back(n_ + i, i - 1, left);
    }
    J = from_triplets(2 * n_, e);
  }

 private:
  static constexpr double kBeta = 1.0;
  int n_;
  bool with_jacobian_;
};

class Switching final : public Problem {
 public:
  Switching() : Problem(Parameters{}) {}
  std::string_view name() const override { return "test-switching"; }
  Vec initial_state() const override { return Eigen::Vector3d(1.0, 0.0, 0.0); }
  double default_t_end() const override { return 10.0; }
  bool has_jacobian() const override { return true; }

 protected:
  // s(u) = exp(-1/u) for u > 0, else 0: smooth (C-infinity), and exactly zero for u <= 0.
  static double s(double u) { return u > 0.0 ? std::exp(-1.0 / u) : 0.0; }
  void eval_rhs(double, CRef y, VRef dydt) const override { dydt << -y[1], y[0], -y[2] + s(y[0]); }
  // The (2, 0) entry s'(y1) = s(y1) / y1^2 is stored only while y1 > 0.
  void eval_jacobian(double, CRef y, SpMat& J) const override {
    Triplets e = {{0, 1, -1.0}, {1, 0, 1.0}, {2, 2, -1.0}};
    if (y[0] > 0.0) e.emplace_back(2, 0, s(y[0]) / (y[0] * y[0]));
    J = from_triplets(3, e);
  }
};

// ---------------------------------------------------------------------------------------------
// Helpers

using Settings = std::vector<std::pair<std::string, std::string>>;

std::unique_ptr<Integrator> make(const IntegratorEntry& entry, const Settings& settings = {}) {
  Parameters options(entry.options);
  for (const auto& [name, value] : settings) options.set(name, value);
  return entry.make(options);
}

CvodeIntegrator& as_cvode(Integrator& m) {
  return dynamic_cast<CvodeIntegrator&>(m);
}
ArkodeIntegrator& as_arkode(Integrator& m) {
  return dynamic_cast<ArkodeIntegrator&>(m);
}

struct Outcome {
  Vec y;
  StepStatus status = StepStatus::ok;
  StepStats stats;
};

// n steps of h = t_end / n from (0, y0), at t_k = k h.
Outcome run(Integrator& m, const Problem& p, double t_end, long n) {
  Outcome r;
  r.y = p.initial_state();
  m.init(p, 0.0, r.y);
  const double h = t_end / static_cast<double>(n);
  for (long k = 0; k < n && r.status == StepStatus::ok; ++k)
    r.status = m.step(p, static_cast<double>(k) * h, h, r.y, r.stats);
  return r;
}

// The states at `times` (non-decreasing, > 0) from (0, y0), one step() per interval.
std::vector<Vec> states_at(Integrator& m, const Problem& p, const std::vector<double>& times) {
  Vec y = p.initial_state();
  m.init(p, 0.0, y);
  std::vector<Vec> out;
  double t = 0.0;
  for (double target : times) {
    StepStats stats;
    EXPECT_EQ(m.step(p, t, target - t, y, stats), StepStatus::ok) << stats.message;
    out.push_back(y);
    t = target;
  }
  return out;
}

std::vector<double> sample_times(double t_end, int samples) {
  std::vector<double> times;
  for (int j = 1; j <= samples; ++j) times.push_back(t_end * j / samples);
  return times;
}

double max_exact_error(const Problem& p, const std::vector<double>& times,
                       const std::vector<Vec>& states) {
  double e = 0.0;
  for (std::size_t i = 0; i < times.size(); ++i)
    e = std::max(e, mixed_error(states[i], *p.exact(times[i])));
  return e;
}

// One classical RK4 step, written out as in the textbook: the yardstick for the peers.
Vec textbook_rk4_step(const Problem& p, double t, double h, const Vec& y) {
  Vec k1(y.size()), k2(y.size()), k3(y.size()), k4(y.size());
  p.rhs(t, y, k1);
  p.rhs(t + h / 2, y + h / 2 * k1, k2);
  p.rhs(t + h / 2, y + h / 2 * k2, k3);
  p.rhs(t + h, y + h * k3, k4);
  return y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
}

// ---------------------------------------------------------------------------------------------
// The RK4 peers: arkode-rk4 and odeint-rk4

std::vector<const IntegratorEntry*> rk4_peers() {
  std::vector<const IntegratorEntry*> peers = {&arkode_rk4_entry()};
#ifdef ODESTUDY_HAVE_ODEINT
  peers.push_back(&odeint_rk4_entry());
#endif
  return peers;
}

class PeerRk4 : public ::testing::TestWithParam<const IntegratorEntry*> {};

TEST_P(PeerRk4, DeclaresOrderFour) {
  EXPECT_EQ(GetParam()->info.order, 4);
  EXPECT_EQ(GetParam()->info.family, Family::peer);
  EXPECT_FALSE(GetParam()->info.adaptive);
}

// Four right-hand-side evaluations a step, counted by the problem, not declared.
TEST_P(PeerRk4, CostsFourEvaluationsPerStep) {
  const Growth p;
  const auto m = make(*GetParam());
  Vec y = p.initial_state();
  m->init(p, 0.0, y);
  p.reset_counters();
  constexpr long steps = 50;
  const double h = 0.05;
  StepStats stats;
  for (long k = 0; k < steps; ++k) ASSERT_EQ(m->step(p, k * h, h, y, stats), StepStatus::ok);
  EXPECT_EQ(p.counters().rhs, 4 * steps);
  if (auto* ark = dynamic_cast<ArkodeIntegrator*>(m.get())) {
    EXPECT_EQ(ark->solver_counters().steps, steps);
    EXPECT_EQ(ark->solver_counters().rhs_evals, 4 * steps);
  }
}

// Step by step the textbook formula, to rounding: a wrong coefficient, a wrong stage time
// (the problem is non-autonomous) or a reused stale stage would show at 1e-4 or more. The
// bound allows a few ulps per step for a different order of the floating-point operations.
TEST_P(PeerRk4, MatchesTheTextbookFormula) {
  const Growth growth;
  const Rotation rotation;
  for (const Problem* p : std::initializer_list<const Problem*>{&growth, &rotation}) {
    const auto m = make(*GetParam());
    Vec y = p->initial_state();
    Vec yt = y;
    m->init(*p, 0.0, y);
    const double h = 0.25;
    StepStats stats;
    for (int k = 0; k < 20; ++k) {
      ASSERT_EQ(m->step(*p, k * h, h, y, stats), StepStatus::ok);
      yt = textbook_rk4_step(*p, k * h, h, yt);
      EXPECT_LE(mixed_error(y, yt), 20 * (k + 1) * kEps) << p->name() << " step " << k;
    }
  }
}

// The observed order (least-squares slope of log error against log h) is 4 within 0.15, fitted
// where the error is far above round-off (checked) and in the asymptotic range.
TEST_P(PeerRk4, ObservedOrderIsFour) {
  const Growth growth;
  const Rotation rotation;
  for (const Problem* p : std::initializer_list<const Problem*>{&growth, &rotation}) {
    const double t_end = p->default_t_end();
    std::vector<double> hs, errors;
    for (long n = 32; n <= 512; n *= 2) {
      const auto m = make(*GetParam());
      const Outcome r = run(*m, *p, t_end, n);
      ASSERT_EQ(r.status, StepStatus::ok);
      hs.push_back(t_end / static_cast<double>(n));
      errors.push_back(mixed_error(r.y, *p->exact(t_end)));
    }
    // Round-off after n steps is about n eps; the finest run must stay well above it.
    EXPECT_GT(errors.back(), 10 * 512 * kEps) << "finest run near round-off";
    const auto fit = fit_loglog(hs, errors);
    ASSERT_TRUE(fit.has_value());
    EXPECT_NEAR(fit->slope, 4.0, 0.15) << p->name();
  }
}

INSTANTIATE_TEST_SUITE_P(Sundials, PeerRk4, ::testing::ValuesIn(rk4_peers()), [](const auto& info) {
  std::string name = info.param->info.name;
  for (char& c : name)
    if (c == '-') c = '_';
  return name;
});

// ---------------------------------------------------------------------------------------------
// CVODE

// The entries declare what the brief says; their options have valid defaults.
TEST(SundialsCvode, EntriesDeclareTheirMethods) {
  EXPECT_EQ(cvode_bdf_entry().info.name, "cvode-bdf");
  EXPECT_EQ(cvode_bdf_entry().info.order, 5);
  EXPECT_EQ(cvode_adams_entry().info.name, "cvode-adams");
  EXPECT_EQ(cvode_adams_entry().info.order, 12);
  for (const auto* e : {&cvode_bdf_entry(), &cvode_adams_entry()}) {
    EXPECT_EQ(e->info.family, Family::reference);
    EXPECT_TRUE(e->info.adaptive);
    const Parameters defaults(e->options);
    EXPECT_GT(defaults.real("rtol"), 0.0);
    EXPECT_GT(defaults.real("atol"), 0.0);
    EXPECT_EQ(defaults.choice("linear_solver"), "auto");
  }
}

// Global error at rtol = atol = 1e-12: CVODE controls the local error per step, and the global
// error of a stable problem stays within a few hundred times that; 1e-9 leaves a factor 1000.
TEST(SundialsCvode, TightRunsMeetTheExactSolutions) {
  const Decay decay;
  const Rotation rotation;
  const Logistic logistic;
  const Growth growth;
  for (const Problem* p :
       std::initializer_list<const Problem*>{&decay, &rotation, &logistic, &growth}) {
    const auto times = sample_times(p->default_t_end(), 10);
    const Reference bdf = cvode_reference(*p, 0.0, times, 1e-12);
    ASSERT_TRUE(bdf.exact_error.has_value());
    EXPECT_LT(*bdf.exact_error, 1e-9) << p->name() << " bdf";
    for (const char* iteration : {"newton", "fixed-point"}) {
      const auto adams =
          make(cvode_adams_entry(),
               {{"rtol", "1e-12"}, {"atol", "1e-12"}, {"nonlinear_solver", iteration}});
      EXPECT_LT(max_exact_error(*p, times, states_at(*adams, *p, times)), 1e-9)
          << p->name() << " adams " << iteration;
    }
  }
}

// CVODE's nfe is every evaluation it makes, except those for difference-quotient Jacobians
// (or J v), which it reports separately as nfeLS: the problem's own count must be their sum,
// and its Jacobian count CVODE's nje plus the analytic J v setups - also across the
// reinitialization that a discontinuous call causes.
TEST(SundialsCvode, CountersAgreeWithTheProblemsCounts) {
  struct Case {
    const IntegratorEntry* entry;
    std::string solver;  // linear_solver, or "fixed-point" (Adams without linear solves)
    bool analytic;
  };
  const std::vector<Case> cases = {
      {&cvode_bdf_entry(), "dense", true},
      {&cvode_bdf_entry(), "dense", false},
      {&cvode_bdf_entry(), "klu", true},
      {&cvode_bdf_entry(), "spgmr", true},
      {&cvode_bdf_entry(), "spgmr", false},
      {&cvode_adams_entry(), "dense", false},
      {&cvode_adams_entry(), "fixed-point", false},
  };
  for (const Case& c : cases) {
    const FpuChain p(10, c.analytic);
    const auto m = c.solver == "fixed-point" ? make(*c.entry, {{"nonlinear_solver", c.solver}})
                                             : make(*c.entry, {{"linear_solver", c.solver}});
    const std::string what =
        c.entry->info.name + " " + c.solver + (c.analytic ? " (analytic J)" : " (no J)");
    Vec y = p.initial_state();
    m->init(p, 0.0, y);
    p.reset_counters();
    StepStats stats;
    for (int k = 0; k < 10; ++k) ASSERT_EQ(m->step(p, 0.5 * k, 0.5, y, stats), StepStatus::ok);
    y *= 0.5;  // not the continuation: CVODE restarts
    ASSERT_EQ(m->step(p, 5.0, 1.0, y, stats), StepStatus::ok) << what;
    const CvodeCounters c2 = as_cvode(*m).solver_counters();
    EXPECT_EQ(c2.restarts, 1) << what;
    EXPECT_EQ(p.counters().rhs, c2.rhs_evals + c2.lin_rhs_evals) << what;
    EXPECT_EQ(p.counters().jacobian, c.analytic ? c2.jacobian_evals + c2.jtimes_setups : 0) << what;
    EXPECT_EQ(stats.newton_iterations, c2.newton_iterations) << what;
    EXPECT_EQ(stats.linear_iterations, c2.linear_iterations) << what;
    // The branches the sums stand for are really taken.
    if (c.analytic) {
      EXPECT_GT(p.counters().jacobian, 0) << what;
    }
    if (!c.analytic && c.solver != "fixed-point") {
      EXPECT_GT(c2.lin_rhs_evals, 0) << what;
    }
    if (c.solver == "spgmr") {
      EXPECT_GT(c2.linear_iterations, 0) << what;
    }
  }
}

// Which linear solver `auto` takes, and that init() installs the requested one.
TEST(SundialsCvode, AutoLinearSolverFollowsSizeAndJacobian) {
  EXPECT_EQ(auto_linear_solver(Decay{}), CvodeLinearSolver::dense);
  EXPECT_EQ(auto_linear_solver(FpuChain(100, true)), CvodeLinearSolver::dense);  // 200 unknowns
  EXPECT_EQ(auto_linear_solver(FpuChain(101, true)), CvodeLinearSolver::klu);
  EXPECT_EQ(auto_linear_solver(FpuChain(101, false)), CvodeLinearSolver::spgmr);
  const FpuChain big(101, true);
  const auto m = make(cvode_bdf_entry());
  m->init(big, 0.0, big.initial_state());
  EXPECT_EQ(as_cvode(*m).linear_solver(), CvodeLinearSolver::klu);
}

// Dense LU and KLU solve the same Newton systems exactly (to round-off), so CVODE takes the
// same decisions with either: the same steps and Newton iterations, and states that differ by
// round-off, far below the tolerance (rtol/10 here; a misplaced entry or a missing diagonal in
// the sparse path would move the Newton iterates by the Newton tolerance, ~rtol). The rotation
// has no stored diagonal; the switching problem's Jacobian pattern changes three times.
TEST(SundialsCvode, DenseAndKluTakeTheSameSteps) {
  const FpuChain chain(20, true);
  const Rotation rotation;
  const Switching switching;
  const Decay decay;
  for (const Problem* p :
       std::initializer_list<const Problem*>{&chain, &rotation, &switching, &decay}) {
    const double rtol = 1e-9;
    Outcome runs[2];
    CvodeCounters counters[2];
    const char* solvers[2] = {"dense", "klu"};
    for (int i = 0; i < 2; ++i) {
      const auto m = make(cvode_bdf_entry(),
                          {{"rtol", "1e-9"}, {"atol", "1e-9"}, {"linear_solver", solvers[i]}});
      runs[i] = run(*m, *p, p->default_t_end(), 20);
      ASSERT_EQ(runs[i].status, StepStatus::ok) << p->name() << " " << solvers[i];
      EXPECT_EQ(linear_solver_name(as_cvode(*m).linear_solver()), solvers[i]);
      counters[i] = as_cvode(*m).solver_counters();
    }
    EXPECT_EQ(counters[0].steps, counters[1].steps) << p->name();
    EXPECT_EQ(counters[0].newton_iterations, counters[1].newton_iterations) << p->name();
    EXPECT_EQ(counters[0].jacobian_evals, counters[1].jacobian_evals) << p->name();
    EXPECT_LT(mixed_error(runs[0].y, runs[1].y), rtol / 10) << p->name();
  }
}

// Every linear solver reaches the tolerance-level accuracy: within 1000 rtol (the factor of
// the other CVODE tests) of an rtol-1e-13 run. GMRES and CG solve inexactly (to CVODE's
// linear tolerance), so their answers differ from the direct ones at that level; CG runs on
// the decay, whose Newton matrix is symmetric positive definite.
TEST(SundialsCvode, EveryLinearSolverMeetsTheTolerance) {
  const FpuChain chain(20, true);
  const Rotation rotation;
  const Switching switching;
  const Decay decay;
  struct Case {
    const Problem* p;
    std::vector<std::string> solvers;
  };
  const std::vector<Case> cases = {{&chain, {"dense", "klu", "spgmr"}},
                                   {&rotation, {"dense", "klu", "spgmr"}},
                                   {&switching, {"dense", "klu", "spgmr"}},
                                   {&decay, {"dense", "klu", "spgmr", "pcg"}}};
  const double rtol = 1e-9;
  for (const Case& c : cases) {
    const double t_end = c.p->default_t_end();
    const auto tight = make(cvode_bdf_entry(), {{"rtol", "1e-13"}, {"atol", "1e-13"}});
    const Vec reference = run(*tight, *c.p, t_end, 1).y;
    for (const std::string& solver : c.solvers) {
      const auto m =
          make(cvode_bdf_entry(), {{"rtol", "1e-9"}, {"atol", "1e-9"}, {"linear_solver", solver}});
      const Outcome r = run(*m, *c.p, t_end, 1);
      ASSERT_EQ(r.status, StepStatus::ok)
          << c.p->name() << " " << solver << ": " << r.stats.message;
      EXPECT_LT(mixed_error(r.y, reference), 1000 * rtol) << c.p->name() << " " << solver;
      if (solver == "spgmr" || solver == "pcg") {
        EXPECT_GT(r.stats.linear_iterations, 0) << c.p->name() << " " << solver;
      }
    }
  }
}

TEST(SundialsCvode, RefusesSolversTheProblemCannotSupport) {
  const FpuChain no_jacobian(5, false);
  const auto klu = make(cvode_bdf_entry(), {{"linear_solver", "klu"}});
  const auto why = klu->not_applicable(no_jacobian);
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("klu"), std::string::npos) << *why;
  EXPECT_THROW(klu->init(no_jacobian, 0.0, no_jacobian.initial_state()), std::invalid_argument);
  EXPECT_FALSE(make(cvode_bdf_entry())->not_applicable(no_jacobian).has_value());
}

// A step that needs more internal steps than max_steps is a solver error whose message names
// the call and the flag; the integrator is usable again afterwards (it restarts).
TEST(SundialsCvode, StepLimitIsASolverErrorNamingTheFlag) {
  const Decay p;
  const auto m = make(cvode_bdf_entry(), {{"max_steps", "3"}, {"rtol", "1e-10"}});
  Vec y = p.initial_state();
  m->init(p, 0.0, y);
  StepStats stats;
  EXPECT_EQ(m->step(p, 0.0, 2.0, y, stats), StepStatus::solver_error);
  EXPECT_NE(stats.message.find("CVode failed: CV_TOO_MUCH_WORK (-1)"), std::string::npos)
      << stats.message;
  y = p.initial_state();
  StepStats again;
  EXPECT_EQ(m->step(p, 0.0, 1e-9, y, again), StepStatus::ok) << again.message;  // one step
}

// A call whose (t, y) is not the continuation of the last step starts a new initial value
// problem there: without the restart CVODE would carry on from its own state. Continuing calls
// at t_k = k h (not the accumulated t + h) do not restart.
TEST(SundialsCvode, RestartsOnADiscontinuousCall) {
  const Decay p;
  const auto m = make(cvode_bdf_entry(), {{"rtol", "1e-10"}, {"atol", "1e-10"}});
  auto& cvode = as_cvode(*m);
  Vec y = p.initial_state();
  m->init(p, 0.0, y);
  StepStats stats;
  const double h = 0.1;
  for (int k = 0; k < 10; ++k) ASSERT_EQ(m->step(p, k * h, h, y, stats), StepStatus::ok);
  EXPECT_EQ(cvode.solver_counters().restarts, 0);
  const double tolerance = 1e-7;  // global error at rtol 1e-10, factor 1000
  EXPECT_LT(mixed_error(y, *p.exact(1.0)), tolerance);

  // A jump in time, with a new state: y(t) = y5 exp(-k (t - 5)).
  const Vec y5 = Eigen::Vector3d(2.0, 1.0, -1.0);
  y = y5;
  ASSERT_EQ(m->step(p, 5.0, 0.5, y, stats), StepStatus::ok);
  EXPECT_EQ(cvode.solver_counters().restarts, 1);
  const Vec decay_factor = (*p.exact(0.5)).cwiseQuotient(p.initial_state());
  EXPECT_LT(mixed_error(y, y5.cwiseProduct(decay_factor)), tolerance);

  // The same time, a changed state.
  y *= 3.0;
  const Vec y55 = y;
  ASSERT_EQ(m->step(p, 5.5, 0.5, y, stats), StepStatus::ok);
  EXPECT_EQ(cvode.solver_counters().restarts, 2);
  EXPECT_LT(mixed_error(y, y55.cwiseProduct(decay_factor)), tolerance);
}

// ---------------------------------------------------------------------------------------------
// ARKODE adaptive

TEST(SundialsArkode, AdaptiveErkMeetsTheExactSolutionsAndCountsAgree) {
  const Rotation rotation;
  const Logistic logistic;
  const Growth growth;
  for (const Problem* p : std::initializer_list<const Problem*>{&rotation, &logistic, &growth}) {
    const auto m = make(arkode_erk_entry(), {{"rtol", "1e-10"}, {"atol", "1e-10"}});
    const auto times = sample_times(p->default_t_end(), 10);
    p->reset_counters();
    const auto states = states_at(*m, *p, times);
    EXPECT_LT(max_exact_error(*p, times, states), 1e-7) << p->name();  // factor 1000
    EXPECT_EQ(p->counters().rhs, as_arkode(*m).solver_counters().rhs_evals) << p->name();
  }
}

TEST(SundialsArkode, AdaptiveErkRestartsOnADiscontinuousCall) {
  const Decay p;
  const auto m = make(arkode_erk_entry(), {{"rtol", "1e-10"}, {"atol", "1e-10"}});
  Vec y = p.initial_state();
  m->init(p, 0.0, y);
  StepStats stats;
  ASSERT_EQ(m->step(p, 0.0, 1.0, y, stats), StepStatus::ok);
  const Vec y5 = Eigen::Vector3d(2.0, 1.0, -1.0);
  y = y5;
  ASSERT_EQ(m->step(p, 5.0, 0.5, y, stats), StepStatus::ok);
  const Vec decay_factor = (*p.exact(0.5)).cwiseQuotient(p.initial_state());
  EXPECT_LT(mixed_error(y, y5.cwiseProduct(decay_factor)), 1e-7);
}

// ---------------------------------------------------------------------------------------------
// References

// The floor is honest: the measured error against the exact solution is within a factor 10 of
// the estimate, either way. The estimate |y(rtol) - y(rtol/10)| lies between
// (1 - 10^-a) |e(rtol)| and (1 + 10^-a) |e(rtol)| when CVODE's error scales like rtol^a, so the
// factor 10 holds for any a > 0.05; it fails only when the error does not shrink with the
// tolerance at all (or a bug breaks the estimate). Checked at a tolerance where truncation
// error dominates (1e-8) and at the reference tolerance (1e-12).
TEST(CvodeReference, FloorIsHonest) {
  const Decay decay;
  const Rotation rotation;
  const Logistic logistic;
  const Growth growth;
  for (const Problem* p :
       std::initializer_list<const Problem*>{&decay, &rotation, &logistic, &growth}) {
    for (double rtol : {1e-8, 1e-12}) {
      const Reference r = cvode_reference(*p, 0.0, sample_times(p->default_t_end(), 10), rtol);
      ASSERT_TRUE(r.exact_error.has_value());
      EXPECT_GT(r.floor, 0.0);
      EXPECT_LE(*r.exact_error, 10.0 * r.floor)
          << p->name() << " rtol " << rtol << ": error " << *r.exact_error << ", floor " << r.floor;
      EXPECT_LE(r.floor, 10.0 * *r.exact_error)
          << p->name() << " rtol " << rtol << ": error " << *r.exact_error << ", floor " << r.floor;
      EXPECT_EQ(r.floor_method, "vs rtol/10 run");
    }
  }
}

// A problem without an exact solution gets CVODE; the problem's counters keep running and the
// reference's cost is their increase; states are at the requested times, t0 included.
TEST(CvodeReference, CvodeForProblemsWithoutExactSolution) {
  const FpuChain p(20, true);
  p.reset_counters();
  const long before = 123;  // pretend a caller has already counted: the reference must not reset
  Vec dydt(p.initial_state().size());
  for (long i = 0; i < before; ++i) p.rhs(0.0, p.initial_state(), dydt);
  const std::vector<double> times = {0.0, 1.0, 1.0, 5.0, 10.0};
  const Reference r = make_reference(p, 0.0, times);
  EXPECT_EQ(r.source, "cvode-bdf");
  EXPECT_EQ(r.rtol, 1e-12);
  EXPECT_FALSE(r.exact_error.has_value());
  ASSERT_EQ(r.states.size(), times.size());
  EXPECT_EQ(r.states[0], p.initial_state());
  EXPECT_EQ(r.states[1], r.states[2]);
  EXPECT_GT(r.floor, 0.0);
  EXPECT_LT(r.floor, 1e-9);
  EXPECT_GT(r.cost.rhs, 0);
  EXPECT_GT(r.cost.jacobian, 0);
  EXPECT_EQ(p.counters().rhs, before + r.cost.rhs);
}

TEST(CvodeReference, ExactSolutionWhenThereIsOne) {
  const Rotation p;
  const auto times = sample_times(10.0, 5);
  const Reference r = make_reference(p, 0.0, times);
  EXPECT_EQ(r.source, "exact");
  EXPECT_EQ(r.floor_method, "exact");
  EXPECT_LE(r.floor, 10 * kEps);
  EXPECT_EQ(r.cost.rhs, 0);
  for (std::size_t i = 0; i < times.size(); ++i) EXPECT_EQ(r.states[i], *p.exact(times[i]));
}

TEST(CvodeReference, RejectsTimesOutOfOrder) {
  const Logistic p;
  EXPECT_THROW(cvode_reference(p, 0.0, {1.0, 0.5}), std::invalid_argument);
  EXPECT_THROW(cvode_reference(p, 1.0, {0.5, 2.0}), std::invalid_argument);
  EXPECT_THROW(make_reference(p, 1.0, {0.5, 2.0}), std::invalid_argument);
}

}  // namespace
}  // namespace odestudy
