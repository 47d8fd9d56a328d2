// Table-driven tests over every (problem, integrator) pair: measured orders, refusals with
// reasons, exact one-step amplification on the linear problems, and evaluation counters.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "odestudy/analysis/convergence.hpp"
#include "odestudy/analysis/run_summary.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

struct Case {
  std::string problem;
  std::vector<std::string> sets;
  std::string label;
  double t_end = 0.0;  // 0: the problem's default
};

const std::vector<Case>& cases() {
  static const std::vector<Case> c = {
      {"exponential-decay", {}, "decay"},
      {"rotating-field", {}, "rotating"},
      {"damped-spring", {}, "spring"},                   // nonlinear, CVODE reference
      {"damped-spring", {"spin=0"}, "spring_1d_exact"},  // exact damped oscillator
      {"damped-spring", {"kd=0", "law=strain", "anchored=true"}, "spring_undamped"},
      {"cloth", {"n=4"}, "cloth", 0.05},  // the audit's small cloth
  };
  return c;
}

bool fixed_step(const IntegratorEntry& e) {
  return !e.info.adaptive;
}

class OrderAudit : public ::testing::TestWithParam<std::tuple<std::size_t, std::string>> {};

// Every declared order is measured on every applicable problem, within 0.15 of theory.
TEST_P(OrderAudit, ObservedOrderAgreesWithTheory) {
  const Case& c = cases()[std::get<0>(GetParam())];
  const IntegratorEntry& e = *find_integrator(std::get<1>(GetParam()));
  auto p = make_problem(c.problem, c.sets);
  ConvergenceOptions o;  // exactly what `odestudy convergence` runs
  o.t_end = c.t_end;
  const AuditReference ref = audit_reference(*p, o);
  const ConvergenceRow row = audit_convergence(*p, e, ref, o);
  if (row.status == "n/a") {
    // A refusal needs a structural reason: no x'' view, or (projection methods) no
    // constraints, or (the CG solvers) no stiffness matrix.
    const MechanicalSystem* m = p->mechanical();
    const bool structural = m == nullptr ||
                            (e.info.name == "verlet-constrained" && m->constraints() == nullptr) ||
                            !m->has_force_jacobians();
    EXPECT_TRUE(structural) << e.info.name << " refused " << c.label << ": " << row.reason;
    EXPECT_FALSE(row.reason.empty());
    return;
  }
  ASSERT_EQ(row.status, "ok") << row.reason;
  if (!fixed_step(e)) {
    // Adaptive methods: the tolerance sweep must reach errors well below the loosest rtol.
    ASSERT_FALSE(row.points.empty());
    EXPECT_LT(row.points.back().error_final, 1e-6) << "tightest rtol barely improves the error";
    return;
  }
  ASSERT_TRUE(row.observed_order_max.has_value()) << row.reason;
  ASSERT_TRUE(row.expected_order.has_value());
  // The stiff cloth reaches the reference floor before RK4's asymptotic range: the audit may
  // call that pre-asymptotic only for slopes above the order that fall toward it (a defect
  // lowers the order instead).
  if (row.verdict == "pre-asymptotic") {
    EXPECT_EQ(c.problem, "cloth") << row.reason;
    EXPECT_GT(*row.observed_order_max, *row.expected_order);
  } else {
    EXPECT_NEAR(*row.observed_order_max, *row.expected_order, o.tolerance)
        << e.info.name << " on " << c.label << " (" << row.verdict << ")";
    EXPECT_EQ(row.verdict, "agrees") << row.reason;
  }
}

std::vector<std::tuple<std::size_t, std::string>> all_pairs() {
  std::vector<std::tuple<std::size_t, std::string>> pairs;
  for (std::size_t i = 0; i < cases().size(); ++i)
    for (const auto& name : integrator_names()) pairs.emplace_back(i, name);
  return pairs;
}

std::string pair_name(const ::testing::TestParamInfo<std::tuple<std::size_t, std::string>>& i) {
  std::string n = cases()[std::get<0>(i.param)].label + "_" + std::get<1>(i.param);
  for (char& ch : n)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return n;
}

INSTANTIATE_TEST_SUITE_P(AllPairs, OrderAudit, ::testing::ValuesIn(all_pairs()), pair_name);

// Methods that need the x'' view refuse exponential decay with a reason; all others run it.
TEST(Applicability, MechanicalMethodsRefuseDecayWithAReason) {
  auto decay = make_problem("exponential-decay");
  auto rotating = make_problem("rotating-field");
  for (const auto& e : integrator_registry()) {
    auto m = make_integrator(e.info.name);
    if (e.info.name != "verlet-constrained") {  // it needs constraints; the field has none
      EXPECT_FALSE(m->not_applicable(*rotating).has_value()) << e.info.name;
    }
    auto why = m->not_applicable(*decay);
    if (e.info.family == Family::symplectic) {
      ASSERT_TRUE(why.has_value()) << e.info.name;
      EXPECT_NE(why->find("second-order"), std::string::npos) << *why;
    }
  }
}

// One step on y' = lambda y with y0 = 1 returns R(h lambda). The stability polynomials (and
// implicit midpoint's Padé approximant) are pinned exactly: a changed coefficient fails here.
TEST(Amplification, OneStepOnDecayIsTheStabilityFunction) {
  const double k = 1.0;
  auto decay = make_problem("exponential-decay", {"k=1"});
  const std::map<std::string, std::function<double(double)>> R = {
      {"explicit-euler", [](double z) { return 1 + z; }},
      {"midpoint", [](double z) { return 1 + z + z * z / 2; }},
      {"heun", [](double z) { return 1 + z + z * z / 2; }},
      {"rk4", [](double z) { return 1 + z + z * z / 2 + z * z * z / 6 + z * z * z * z / 24; }},
      {"implicit-euler", [](double z) { return 1 / (1 - z); }},
      {"implicit-midpoint", [](double z) { return (1 + z / 2) / (1 - z / 2); }},
  };
  for (const auto& [name, r] : R) {
    for (double h : {0.1, 0.5, 1.5, 2.5}) {
      auto m = make_integrator(name);
      Vec y = decay->initial_state();
      m->init(*decay, 0.0, y);
      StepStats s;
      ASSERT_EQ(m->step(*decay, 0.0, h, y, s), StepStatus::ok);
      EXPECT_NEAR(y[0], r(-k * h), 1e-12) << name << " h=" << h;
    }
  }
}

// Explicit Euler on the rotating field grows the radius by exactly sqrt(1 + (omega h)^2) a
// step, whatever h; implicit Euler shrinks it by 1/sqrt(1 + (omega h)^2); implicit midpoint
// keeps it.
TEST(Amplification, RotatingFieldRadius) {
  auto field = make_problem("rotating-field", {"omega=2"});
  for (double h : {1e-3, 0.1, 1.0}) {
    const double w = 2.0 * h;
    for (const auto& [name, factor] :
         std::vector<std::pair<std::string, double>>{{"explicit-euler", std::sqrt(1 + w * w)},
                                                     {"implicit-euler", 1 / std::sqrt(1 + w * w)},
                                                     {"implicit-midpoint", 1.0}}) {
      auto m = make_integrator(name);
      Vec y = field->initial_state();
      m->init(*field, 0.0, y);
      for (int step = 1; step <= 5; ++step) {
        StepStats s;
        ASSERT_EQ(m->step(*field, (step - 1) * h, h, y, s), StepStatus::ok);
        EXPECT_NEAR(y.norm(), std::pow(factor, step), 1e-12 * std::pow(factor, step))
            << name << " h=" << h;
      }
    }
  }
}

// Evaluations a step, counted by the problem itself (not declared by the integrator).
TEST(Counters, EvaluationsPerStep) {
  const std::map<std::string, double> per_step = {
      {"explicit-euler", 1},   {"midpoint", 2}, {"heun", 2},           {"rk4", 4},
      {"symplectic-euler", 1}, {"verlet", 1},   {"velocity-verlet", 1}};
  auto spring = make_problem("damped-spring");
  const long steps = 100;
  for (const auto& [name, n] : per_step) {
    auto m = make_integrator(name);
    RunResult r = integrate(*spring, *m, RunSpec{0.0, 1.0, steps});
    ASSERT_EQ(r.status, RunStatus::ok);
    // Velocity Verlet evaluates the initial force once, then one new force a step.
    const double expected = n * steps + (name == "velocity-verlet" ? 1 : 0);
    EXPECT_EQ(static_cast<double>(r.evals.rhs), expected) << name;
  }
}

// A diverging run is a result: status diverged with the step at which it happened.
TEST(Driver, DivergenceIsReportedWithItsStep) {
  auto decay = make_problem("exponential-decay", {"k=10"});
  auto euler = make_integrator("explicit-euler");
  RunResult r = integrate(*decay, *euler, RunSpec{0.0, 1000.0, 2000});  // k h = 5
  EXPECT_EQ(r.status, RunStatus::diverged);
  ASSERT_TRUE(r.diverged_step.has_value());
  // |1 - k h|^n = 4^n exceeds 1e10 first at n = 17.
  EXPECT_EQ(*r.diverged_step, 17);
  EXPECT_DOUBLE_EQ(r.diverged_t, 17 * 0.5);
}

TEST(Driver, StepCountMustBeAnInteger) {
  EXPECT_EQ(steps_for(0.0, 1.0, 0.1, 1000).steps, 10);
  EXPECT_TRUE(steps_for(0.0, 1.0, 0.3, 1000).error.find("not an integer") != std::string::npos);
  EXPECT_FALSE(steps_for(0.0, 1.0, 1e-12, 1000).error.empty());
}

// Symplectic methods on the undamped spring: energy error bounded and O(h^2) (O(h) for
// symplectic Euler), with no secular drift; explicit Euler's energy grows.
TEST(Energy, SymplecticMethodsKeepTheEnergyBounded) {
  auto spring = make_problem("damped-spring", {"kd=0"});
  auto energy_error = [&](const std::string& name, long steps, double t_end) {
    auto m = make_integrator(name);
    return *run_with_summary(*spring, *m, RunSpec{0.0, t_end, steps}).energy_max_error;
  };
  for (const auto& [name, order] :
       std::vector<std::pair<std::string, double>>{{"verlet", 2},
                                                   {"velocity-verlet", 2},
                                                   {"symplectic-euler", 1},
                                                   {"implicit-midpoint", 2}}) {
    const double e1 = energy_error(name, 2000, 50.0);
    const double e2 = energy_error(name, 4000, 50.0);
    EXPECT_NEAR(std::log2(e1 / e2), order, 0.15) << name;
    // Ten times longer at the same h: still the same bound (no drift).
    const double e_long = energy_error(name, 20000, 500.0);
    EXPECT_LT(e_long, 1.5 * e1) << name;
  }
  EXPECT_GT(energy_error("explicit-euler", 2000, 50.0), 1.0);
}

}  // namespace
}  // namespace odestudy
