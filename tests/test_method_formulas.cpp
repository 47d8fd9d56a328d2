// Each hand-written explicit method's own formula, pinned: a few steps on nonlinear problems
// against the formula written out here from the problem's right-hand side (or acceleration).
// The order audits and the stability functions cannot tell two methods of one class apart: a
// two-stage method with its alpha changed from 1 to 1.1 is still order 2 with the same R(z),
// a wrong stage time is invisible on an autonomous problem, a Verlet that took a_k at the
// wrong velocity is still second order. Here any such change moves the state by h^2 times
// the problem's derivatives (1e-4 and more at these steps), while two correct evaluations of
// one formula in another order differ by rounding alone: a few operations, each off by at
// most eps/2 of a term no larger than the state, hence the bound kUlps eps (1 + |y|_inf).
// The implicit Newton methods are pinned by their equations instead: each step's result
// satisfies its own, to the bound Newton's stopping test implies. The linearized cloth methods
// are checked against a dense solve of theirs (test_cloth_integrators.cpp,
// EachStepSolvesItsOwnEquation).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <initializer_list>
#include <limits>
#include <string>

#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/problem.hpp"
#include "odestudy/problems/registry.hpp"

namespace {

using namespace odestudy;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kUlps = 32.0;

// A forced pendulum, y = (angle, rate): nonlinear in y and explicitly time-dependent, so that
// a stage taken at the wrong time or the wrong state shows.
class ForcedPendulum final : public Problem {
 public:
  ForcedPendulum() : Problem(Parameters{}) {}
  std::string_view name() const override { return "test-forced-pendulum"; }
  Vec initial_state() const override { return Eigen::Vector2d(0.9, -0.4); }
  double default_t_end() const override { return 1.0; }

 protected:
  void eval_rhs(double t, CRef y, VRef dydt) const override {
    dydt[0] = y[1];
    dydt[1] = -std::sin(y[0]) - 0.3 * y[1] * std::abs(y[1]) + 0.8 * std::cos(1.7 * t);
  }
};

void expect_same_state(const Vec& got, const Vec& expected, const std::string& what) {
  ASSERT_EQ(got.size(), expected.size()) << what;
  const double bound = kUlps * kEps * (1.0 + expected.lpNorm<Eigen::Infinity>());
  EXPECT_LE((got - expected).lpNorm<Eigen::Infinity>(), bound) << what;
}

// `steps` steps of `method` (a fresh integrator with its default options, or `options`)
// against `formula`, the method's step written out: the states after every step agree.
void expect_steps_follow(const Problem& p, const std::string& method, double t0, double h,
                         int steps, const std::function<Vec(double, const Vec&)>& formula,
                         const Parameters* options = nullptr) {
  const IntegratorEntry& e = *find_integrator(method);
  auto integrator = e.make(options != nullptr ? *options : Parameters(e.options));
  Vec y = p.initial_state();
  Vec expected = y;
  integrator->init(p, t0, y);
  StepStats stats;
  for (int k = 0; k < steps; ++k) {
    const double t = t0 + k * h;
    ASSERT_EQ(integrator->step(p, t, h, y, stats), StepStatus::ok) << method;
    expected = formula(t, expected);
    expect_same_state(y, expected,
                      method + " on " + std::string(p.name()) + ", step " + std::to_string(k + 1));
  }
}

Vec f(const Problem& p, double t, const Vec& y) {
  Vec d(y.size());
  p.rhs(t, y, d);
  return d;
}

// The first-order methods on the forced pendulum and on the damped spring (3D: its force is
// nonlinear in the positions through the spring's length and depends on the velocities).
TEST(MethodFormulas, ExplicitRungeKuttaMethodsAreTheirFormulas) {
  const ForcedPendulum pendulum;
  const auto spring = make_problem("damped-spring", {"spin=0.7"});
  for (const Problem* p : std::initializer_list<const Problem*>{&pendulum, spring.get()}) {
    const double h = 0.2, t0 = 0.3;
    expect_steps_follow(*p, "explicit-euler", t0, h, 3,
                        [&](double t, const Vec& y) { return Vec(y + h * f(*p, t, y)); });
    expect_steps_follow(*p, "midpoint", t0, h, 3, [&](double t, const Vec& y) {
      const Vec k1 = f(*p, t, y);
      return Vec(y + h * f(*p, t + h / 2, y + h / 2 * k1));
    });
    expect_steps_follow(*p, "heun", t0, h, 3, [&](double t, const Vec& y) {
      const Vec k1 = f(*p, t, y);
      const Vec k2 = f(*p, t + h, y + h * k1);
      return Vec(y + h / 2 * (k1 + k2));
    });
    expect_steps_follow(*p, "rk4", t0, h, 3, [&](double t, const Vec& y) {
      const Vec k1 = f(*p, t, y);
      const Vec k2 = f(*p, t + h / 2, y + h / 2 * k1);
      const Vec k3 = f(*p, t + h / 2, y + h / 2 * k2);
      const Vec k4 = f(*p, t + h, y + h * k3);
      return Vec(y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4));
    });
  }
}

// The mechanical methods on the damped spring, from the acceleration a(t, x, v): symplectic
// Euler, velocity Verlet with its predictor w = v + h a for the damper, position Verlet with
// its Taylor start, its recurrence and its velocity readout (which a_k is taken at).
TEST(MethodFormulas, MechanicalMethodsAreTheirFormulas) {
  const auto spring = make_problem("damped-spring", {"spin=0.7"});
  const MechanicalSystem& m = *spring->mechanical();
  ASSERT_TRUE(m.velocity_dependent());
  const Eigen::Index n = spring->initial_state().size() / 2;
  const double h = 0.05, t0 = 0.1;
  auto acceleration = [&](double t, const Vec& x, const Vec& v) {
    Vec a(n);
    m.acceleration(t, x, v, a);
    return a;
  };
  auto join = [&](const Vec& x, const Vec& v) {
    Vec y(2 * n);
    m.join(x, v, y);
    return y;
  };
  auto split = [&](const Vec& y) {
    Vec x(n), v(n);
    m.split(y, x, v);
    return std::pair<Vec, Vec>{x, v};
  };

  expect_steps_follow(*spring, "symplectic-euler", t0, h, 3, [&](double t, const Vec& y) {
    const auto [x, v] = split(y);
    const Vec v1 = v + h * acceleration(t, x, v);
    return join(x + h * v1, v1);
  });

  // a_k is the a_{k+1} of the step before (taken at the predictor, not at v_{k+1}); the first
  // step evaluates it.
  Vec a_kept;
  expect_steps_follow(*spring, "velocity-verlet", t0, h, 3, [&](double t, const Vec& y) {
    const auto [x, v] = split(y);
    const Vec a = a_kept.size() == 0 ? acceleration(t, x, v) : a_kept;
    const Vec v_half = v + h / 2 * a;
    const Vec x1 = x + h * v_half;
    a_kept = acceleration(t + h, x1, v + h * a);
    return join(x1, v_half + h / 2 * a_kept);
  });

  // Verlet keeps x_{k-1}: the formula here keeps it too.
  Vec x_prev;
  int step = 0;
  expect_steps_follow(*spring, "verlet", t0, h, 4, [&](double t, const Vec& y) {
    const auto [x, v] = split(y);
    const Vec a = acceleration(t, x, v);  // at the reported velocity v_k
    const Vec x1 = step++ == 0 ? Vec(x + h * v + h * h / 2 * a) : Vec(2 * x - x_prev + h * h * a);
    x_prev = x;
    return join(x1, (x1 - x) / h + h / 2 * a);
  });
}

// implicit-euler: y+ = y + h f(t + h, y+); implicit-midpoint: y+ = y + h f(t + h/2, (y + y+)/2),
// each step's result put into its own equation. Newton stops when its update dz satisfies
// |dz|_inf <= tol (1 + |z|_inf); the residual left is then below |I - theta h J|_inf |dz|_inf
// (the update solved the linearization, and what remains is quadratic in dz), with |J|_inf
// <= 50 on both problems (the spring: ks / m = 10 in each of its 3 x 2 coupled entries, the
// damper's 0.5 likewise; the pendulum: 1 + 0.6 |rate|). A method with theta 0.55 instead of
// 1/2, or f taken at t instead of t + h, leaves residuals of h^2 |f'| ~ 1e-3.
TEST(MethodFormulas, ImplicitNewtonStepsSolveTheirOwnEquations) {
  const ForcedPendulum pendulum;
  const auto spring = make_problem("damped-spring", {"spin=0.7"});
  const double h = 0.2, t0 = 0.3, tol = 1e-12;
  for (const Problem* p : std::initializer_list<const Problem*>{&pendulum, spring.get()}) {
    for (const std::string method : {"implicit-euler", "implicit-midpoint"}) {
      const IntegratorEntry& e = *find_integrator(method);
      Parameters options(e.options);
      options.set_value("newton_tol", tol);
      auto integrator = e.make(options);
      const bool midpoint = method == "implicit-midpoint";
      Vec y = p->initial_state();
      integrator->init(*p, t0, y);
      StepStats stats;
      for (int k = 0; k < 3; ++k) {
        const double t = t0 + k * h;
        const Vec before = y;
        ASSERT_EQ(integrator->step(*p, t, h, y, stats), StepStatus::ok) << method;
        const Vec stage = midpoint ? Vec((before + y) / 2) : y;
        const Vec residual = y - before - h * f(*p, t + (midpoint ? h / 2 : h), stage);
        const double bound = (1.0 + h * 50.0) * tol * (1.0 + y.lpNorm<Eigen::Infinity>());
        EXPECT_LE(residual.lpNorm<Eigen::Infinity>(), bound)
            << method << " on " << p->name() << ", step " << k + 1;
        EXPECT_GT((y - before).lpNorm<Eigen::Infinity>(), 1e3 * bound);  // the step moved
      }
    }
  }
}

}  // namespace
