// Energy drift, numerical damping and constraint relaxation (analysis/energy), measured on
// runs and set against theory.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>

#include "cli_run.hpp"
#include "odestudy/analysis/energy.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

constexpr double kPi = std::numbers::pi;

Behaviour classify(const std::function<double(double)>& e) {
  Trend trend(0.0, 100.0);
  for (int k = 0; k <= 10000; ++k) trend.add(0.01 * k, e(0.01 * k));
  return trend.behaviour(1e-12);
}

TEST(Trend, SecularAgainstBounded) {
  EXPECT_EQ(classify([](double t) { return 1e-3 * std::sin(7 * t); }), Behaviour::bounded);
  EXPECT_EQ(classify([](double t) { return 1e-3 * std::sin(7 * t) * std::sin(7 * t); }),
            Behaviour::bounded);
  EXPECT_EQ(classify([](double t) { return 1e-6 * t + 1e-5 * std::sin(7 * t); }),
            Behaviour::growing);
  EXPECT_EQ(classify([](double t) { return std::expm1(0.2 * t); }), Behaviour::growing);
  EXPECT_EQ(classify([](double t) { return -1.0 + std::exp(-t); }), Behaviour::decaying);
  EXPECT_EQ(classify([](double) { return 1e-15; }), Behaviour::bounded);
  Trend line(0.0, 1.0);
  for (int k = 0; k <= 10; ++k) line.add(0.1 * k, 3.0 * 0.1 * k + 2.0);
  EXPECT_NEAR(line.slope(), 3.0, 1e-12);
}

// 200 periods of the undamped rotating spring (nonlinear): symplectic methods keep the energy
// bounded, explicit Euler gains it, implicit Euler and RK4 lose it.
TEST(EnergyRun, BehaviourOnTheUndampedSpring) {
  auto spring = make_problem("damped-spring", {"kd=0"});
  const double period = 2 * kPi / std::sqrt(20.0);
  const long steps = 200 * 40;
  const RunSpec spec{0.0, 200 * period, steps};  // omega h = 2 pi / 40
  const std::map<std::string, Behaviour> expected = {{"symplectic-euler", Behaviour::bounded},
                                                     {"verlet", Behaviour::bounded},
                                                     {"velocity-verlet", Behaviour::bounded},
                                                     {"implicit-midpoint", Behaviour::bounded},
                                                     {"explicit-euler", Behaviour::growing},
                                                     {"implicit-euler", Behaviour::decaying},
                                                     {"rk4", Behaviour::decaying}};
  for (const auto& [name, behaviour] : expected) {
    auto m = make_integrator(name);
    const EnergyRun run = energy_run(*spring, *m, spec);
    ASSERT_NE(run.result.status, RunStatus::failed) << name;
    EXPECT_EQ(run.behaviour, behaviour) << name << " max " << run.max_relative_error;
    EXPECT_EQ(run.normalization, "|E0|");
    if (behaviour == Behaviour::bounded) {
      EXPECT_LT(run.max_relative_error, 0.1) << name;
    }
  }
}

// The damping ratio added to an undamped mode: implicit Euler and its linearized cloth variants
// at |lambda| = 1/sqrt(1 + (omega h)^2), arg lambda = atan(omega h); none for symplectic methods.
TEST(ModalDamping, MatchesTheOneStepMapOnSpringAndCloth) {
  auto spring = make_problem("damped-spring", energy_case("damped-spring")->modal);
  const double omega = std::sqrt(20.0);
  for (double omega_h : {0.05, 0.3, 1.0}) {
    const double h = omega_h / omega;
    const double decay = 0.5 * std::log1p(omega_h * omega_h);
    const double zeta = decay / std::hypot(decay, std::atan(omega_h));
    const ModalDamping d = modal_damping(*spring, *find_integrator("implicit-euler"), h, 20);
    ASSERT_TRUE(d.measured && d.theory) << d.note;
    EXPECT_NEAR(d.measured->damping_ratio, zeta, 1e-9) << omega_h;
    EXPECT_NEAR(d.theory->damping_ratio, zeta, 1e-12) << omega_h;
    EXPECT_NEAR(d.measured->frequency_ratio, std::atan(omega_h) / omega_h, 1e-9) << omega_h;
    for (const char* name : {"verlet", "velocity-verlet", "implicit-midpoint"}) {
      const ModalDamping s = modal_damping(*spring, *find_integrator(name), h, 20);
      ASSERT_TRUE(s.measured) << name << " " << s.note;
      EXPECT_LT(std::abs(s.measured->damping_ratio), 1e-8) << name;
    }
  }
  auto cloth = make_problem("cloth", energy_case("cloth")->modal);
  const double cloth_omega = fastest_mode(*cloth).omega;
  for (const char* name : {"implicit-euler-cg", "baraff-witkin"}) {
    const ModalDamping d = modal_damping(*cloth, *find_integrator(name), 0.5 / cloth_omega, 10);
    ASSERT_TRUE(d.measured && d.theory) << name << " " << d.note;
    EXPECT_NEAR(d.measured->damping_ratio, d.theory->damping_ratio, 1e-6) << name;
  }
}

// The order of the bounded energy error in h, fitted over the quick sweep.
TEST(EnergyReport, OrdersOfTheSymplecticMethods) {
  std::vector<const IntegratorEntry*> methods;
  for (const char* name :
       {"symplectic-euler", "verlet", "velocity-verlet", "implicit-midpoint", "explicit-euler"})
    methods.push_back(find_integrator(name));
  EnergyOptions o;
  o.quick = true;
  const EnergyReport report = energy_report({"damped-spring"}, methods, true, o);
  ASSERT_EQ(report.orders.size(), methods.size());
  for (const EnergyOrder& order : report.orders) {
    if (order.integrator == "explicit-euler") {
      EXPECT_FALSE(order.observed.has_value()) << "its error is not bounded";
      continue;
    }
    ASSERT_TRUE(order.observed.has_value()) << order.integrator << ": " << order.note;
    EXPECT_NEAR(*order.observed, order.expected, 0.15) << order.integrator;
  }
  for (const EnergyRow& r : report.rows) {
    if (r.integrator != "explicit-euler") {
      ASSERT_EQ(r.status, "ok") << r.integrator << " " << r.reason;
    }
    ASSERT_TRUE(r.damping_ratio && r.damping_ratio_theory) << r.integrator << " " << r.reason;
    EXPECT_NEAR(*r.damping_ratio, *r.damping_ratio_theory, 1e-8) << r.integrator;
  }
}

// An adaptive method's energy error follows its tolerance, not the sweep's output step: it
// gets no order row (a fixed-step method does, fitted or with the reason why not).
TEST(EnergyReport, AdaptiveMethodsHaveNoOrderRow) {
  EnergyOptions o;
  o.quick = true;
  const EnergyReport report =
      energy_report({"rotating-field"},
                    {find_integrator("cvode-bdf"), find_integrator("explicit-euler")}, true, o);
  ASSERT_EQ(report.orders.size(), 1u);
  EXPECT_EQ(report.orders[0].integrator, "explicit-euler");
  EXPECT_NE(report.orders[0].note.find("growing"), std::string::npos) << report.orders[0].note;
}

// More Gauss-Seidel sweeps leave less link violation; 0 sweeps (plain Verlet) is the baseline.
TEST(EnergyReport, ConstraintRelaxationImprovesWithSweeps) {
  EnergyOptions o;
  o.quick = true;
  o.dt = 1e-4;
  o.t_end = 1e-3;
  const EnergyReport report =
      energy_report({"cloth"}, {find_integrator("verlet-constrained")}, true, o);
  ASSERT_GE(report.constraints.size(), 3u);
  EXPECT_EQ(report.constraints.front().iterations, 0);
  for (std::size_t i = 1; i < report.constraints.size(); ++i) {
    ASSERT_TRUE(report.constraints[i].max_violation.has_value());
    EXPECT_LT(*report.constraints[i].max_violation, *report.constraints[i - 1].max_violation);
  }
}

TEST(EnergyCli, JsonRowsAndBadInput) {
  const auto o = testing::run_cli(
      "energy --quick --json --problem rotating-field --integrator verlet --integrator "
      "implicit-euler");
  ASSERT_EQ(o.code, 0) << o.err;
  const auto j = nlohmann::json::parse(o.out);
  ASSERT_EQ(j["rows"].size(), 8u);  // 3 sweep steps and one long run each
  for (const auto& r : j["rows"]) {
    for (const char* key : {"problem", "integrator", "dt", "t_end", "max_relative_error",
                            "drift_rate", "behaviour", "damping_ratio"})
      ASSERT_TRUE(r.contains(key)) << key;
    EXPECT_EQ(r["behaviour"], r["integrator"] == "verlet" ? "bounded" : "decaying");
  }
  EXPECT_FALSE(j["orders"].empty());

  for (const char* bad : {"energy --problem exponential-decay", "energy --problem nope",
                          "energy --dt 0.3 --t-end 1", "energy --dt -1"}) {
    const auto e = testing::run_cli(bad);
    EXPECT_EQ(e.code, 2) << bad;
    EXPECT_EQ(std::count(e.err.begin(), e.err.end(), '\n'), 1) << bad << ": " << e.err;
  }
}

// The long runs of the issue: 1e4 periods of the spring's fastest mode (0.1 s).
TEST(EnergyLong, TenThousandPeriodsStayBounded) {
  auto spring = make_problem("damped-spring", {"kd=0"});
  const double period = 2 * kPi / std::sqrt(20.0);
  for (const char* name : {"verlet", "velocity-verlet", "symplectic-euler"}) {
    auto m = make_integrator(name);
    const EnergyRun run = energy_run(*spring, *m, RunSpec{0.0, 1e4 * period, 400000});
    EXPECT_EQ(run.behaviour, Behaviour::bounded) << name;
    EXPECT_LT(std::abs(run.drift_rate) * 1e4 * period, 1e-3) << name;
  }
}

// Every problem with an energy and every integrator, as the report script runs it.
TEST(EnergyCliSlow, QuickJsonOfEverything) {
  const auto o = testing::run_cli("energy --quick --json");
  ASSERT_EQ(o.code, 0) << o.err;
  const auto j = nlohmann::json::parse(o.out);
  std::set<std::string> problems;
  for (const auto& r : j["rows"]) {
    problems.insert(r["problem"].get<std::string>());
    if (r["status"] == "ok") {
      EXPECT_FALSE(r["max_relative_error"].is_null()) << r["problem"] << " " << r["integrator"];
      EXPECT_FALSE(r["series"].empty()) << r["problem"] << " " << r["integrator"];
    }
  }
  EXPECT_TRUE(problems.count("cloth") && problems.count("damped-spring"));
  EXPECT_FALSE(j["constraints"]["rows"].empty());
}

}  // namespace
}  // namespace odestudy
