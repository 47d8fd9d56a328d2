// The capabilities the teaching pages need, each measured: the rotating field's ensemble of
// initial states (phase-space area), Verlet's start-up (the notes' Taylor start against a naive
// one), the local error of one step against the global error, and the command-line flags that
// reach them.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "cli_run.hpp"
#include "odestudy/analysis/convergence.hpp"
#include "odestudy/analysis/driver.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

// The area of the polygon of the ensemble's states (y1, y2 of each copy, in order): shoelace.
double polygon_area(const Vec& y) {
  const Eigen::Index n = y.size() / 2;
  double twice = 0.0;
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index k = (j + 1) % n;
    twice += y[2 * j] * y[2 * k + 1] - y[2 * k] * y[2 * j + 1];
  }
  return 0.5 * std::abs(twice);
}

Vec run_to(const Problem& p, std::string_view method, double h, long steps,
           const Parameters* options = nullptr) {
  auto integrator = options ? make_integrator(method, *options) : make_integrator(method);
  const RunResult r =
      integrate(p, *integrator, RunSpec{0.0, h * static_cast<double>(steps), steps});
  EXPECT_EQ(r.status, RunStatus::ok) << method << ": " << r.message;
  return r.y_final;
}

// A linear one-step map multiplies every area by its determinant: (1 + (omega h)^2) a step for
// explicit Euler, its inverse for implicit Euler, 1 for symplectic Euler and implicit midpoint.
// A polygon is mapped onto the polygon of the mapped vertices, so the measured ratio is the
// determinant's power to round-off (a few ulp a step over 40 steps).
TEST(RotatingFieldEnsemble, AreaScalesByTheDeterminantOfTheStep) {
  const double omega = 1.5, h = 0.1;
  const long steps = 40;
  auto p =
      make_problem("rotating-field", {"omega=1.5", "points=24", "radius=0.2", "y1=0.8", "y2=0.3"});
  const double area0 = polygon_area(p->initial_state());
  // The inscribed 24-gon of the circle of radius 0.2.
  EXPECT_NEAR(area0, 12 * 0.04 * std::sin(2 * std::numbers::pi / 24), 1e-15);
  const double w2 = omega * omega * h * h;
  for (const auto& [method, det] :
       std::vector<std::pair<std::string, double>>{{"explicit-euler", 1 + w2},
                                                   {"implicit-euler", 1 / (1 + w2)},
                                                   {"symplectic-euler", 1.0},
                                                   {"implicit-midpoint", 1.0}}) {
    const double ratio = polygon_area(run_to(*p, method, h, steps)) / area0;
    const double expected = std::pow(det, static_cast<double>(steps));
    EXPECT_NEAR(ratio, expected, 1e-12 * expected) << method;
  }
}

// Every copy of an ensemble moves exactly as a run started from that state alone.
TEST(RotatingFieldEnsemble, CopiesMoveAsSingleRuns) {
  auto ensemble = make_problem("rotating-field", {"points=5", "radius=0.3", "y1=-0.5", "y2=2"});
  const Vec y0 = ensemble->initial_state();
  for (const char* method : {"explicit-euler", "rk4", "verlet", "implicit-euler"}) {
    const Vec all = run_to(*ensemble, method, 0.05, 30);
    for (Eigen::Index j = 0; j < 5; ++j) {
      auto single = make_problem("rotating-field", {fmt::format("y1={:.17g}", y0[2 * j]),
                                                    fmt::format("y2={:.17g}", y0[2 * j + 1])});
      const Vec one = run_to(*single, method, 0.05, 30);
      EXPECT_NEAR(all[2 * j], one[0], 1e-13) << method << " copy " << j;
      EXPECT_NEAR(all[2 * j + 1], one[1], 1e-13) << method << " copy " << j;
    }
  }
}

// The exact solution rotates every initial state: RK4 at h = 1e-3 meets it to its own error.
TEST(RotatingFieldEnsemble, ExactSolutionRotatesEveryState) {
  auto p = make_problem("rotating-field", {"omega=2", "points=3", "radius=0.5", "y1=0.2"});
  const Vec y = run_to(*p, "rk4", 1e-3, 1000);
  // RK4's global error on the oscillator: about T omega^5 h^4 / 120 |y| ~ 1e-12.
  EXPECT_LT((y - *p->exact(1.0)).lpNorm<Eigen::Infinity>(), 1e-11);
  // The invariant is the sum of the copies' radii squared.
  EXPECT_NEAR(*p->energy(y), *p->energy(p->initial_state()), 1e-11);
}

// The notes' start x1 = x0 + h v0 + h^2/2 a0 and the naive x1 = x0 + h v0, from one step.
TEST(VerletStart, FirstStepIsTheChosenFormula) {
  auto spring = make_problem("damped-spring", {"kd=0", "spin=0.7"});
  const MechanicalSystem& m = *spring->mechanical();
  const Vec y0 = spring->initial_state();
  Vec x0(6), v0(6), a0(6);
  m.split(y0, x0, v0);
  m.acceleration(0.0, x0, v0, a0);
  const double h = 0.01;
  for (const char* start : {"taylor", "euler"}) {
    Parameters options(find_integrator("verlet")->options);
    options.set("start", start);
    const Vec y1 = run_to(*spring, "verlet", h, 1, &options);
    Vec x1(6), v1(6);
    m.split(y1, x1, v1);
    const Vec expected = x0 + h * v0 + (std::string(start) == "taylor" ? 0.5 * h * h : 0.0) * a0;
    EXPECT_LT((x1 - expected).lpNorm<Eigen::Infinity>(), 1e-15) << start;
  }
}

ConvergenceRow audit(std::string_view problem, std::string_view method,
                     const std::vector<std::string>& opts, bool local) {
  auto p = make_problem(problem);
  ConvergenceOptions o;
  o.local = local;
  const IntegratorEntry& e = *find_integrator(method);
  Parameters options(e.options);
  for (const auto& a : opts) {
    const auto [k, v] = split_assignment(a);
    options.set(k, v);
  }
  return audit_convergence(*p, e, options, audit_reference(*p, o), o);
}

// The naive start's O(h^2) error in x1 is an O(h) error in the initial velocity: the global
// error drops to first order; the Taylor start keeps order 2. Measured on the exact oscillator
// and on the nonlinear spring (CVODE reference).
TEST(VerletStart, NaiveStartMakesTheMethodFirstOrder) {
  for (const char* problem : {"rotating-field", "damped-spring"}) {
    const ConvergenceRow naive = audit(problem, "verlet", {"start=euler"}, false);
    ASSERT_TRUE(naive.observed_order_max) << problem;
    EXPECT_EQ(naive.expected_order, 1);
    EXPECT_NEAR(*naive.observed_order_max, 1.0, 0.15) << problem;
    const ConvergenceRow taylor = audit(problem, "verlet", {}, false);
    ASSERT_TRUE(taylor.observed_order_max) << problem;
    EXPECT_NEAR(*taylor.observed_order_max, 2.0, 0.15) << problem;
  }
}

// One step of a method of order p errs by O(h^(p+1)); N = T/h of them accumulate to O(h^p).
TEST(LocalError, OneStepErrsOneOrderHigherThanTheRun) {
  for (const auto& [method, p] : std::vector<std::pair<std::string, int>>{
           {"explicit-euler", 1}, {"midpoint", 2}, {"rk4", 4}}) {
    const ConvergenceRow local = audit("rotating-field", method, {}, true);
    ASSERT_TRUE(local.observed_order_max) << method;
    EXPECT_EQ(local.expected_order, p + 1);
    EXPECT_NEAR(*local.observed_order_max, p + 1, 0.15) << method;
    EXPECT_EQ(local.verdict, "agrees") << method;
    for (const auto& pt : local.points) EXPECT_EQ(pt.rhs_evals, method == "rk4" ? 4 : p) << method;
    const ConvergenceRow global = audit("rotating-field", method, {}, false);
    EXPECT_NEAR(*global.observed_order_max, p, 0.15) << method;
  }
}

using testing::run_cli;

TEST(TeachingCli, ConvergenceTakesOptionsAndTheLocalError) {
  auto o = run_cli(
      "convergence --problem rotating-field --integrator verlet --opt start=euler --quick --json");
  ASSERT_EQ(o.code, 0) << o.err;
  auto j = nlohmann::json::parse(o.out);
  EXPECT_EQ(j["options"][0], "start=euler");
  EXPECT_EQ(j["rows"][0]["expected_order"], 1);
  EXPECT_EQ(j["rows"][0]["verdict"], "agrees");
  o = run_cli("convergence --problem rotating-field --integrator rk4 --local --quick --json");
  ASSERT_EQ(o.code, 0) << o.err;
  j = nlohmann::json::parse(o.out);
  EXPECT_NE(j["error"].get<std::string>().find("local"), std::string::npos);
  EXPECT_EQ(j["rows"][0]["expected_order"], 5);
  for (const char* bad : {"--opt bogus=1", "--opt start=sideways", "--opt start"}) {
    const auto e =
        run_cli(std::string("convergence --problem rotating-field --integrator verlet ") + bad);
    EXPECT_EQ(e.code, 2) << bad;
    EXPECT_EQ(std::count(e.err.begin(), e.err.end(), '\n'), 1) << e.err;
    EXPECT_NE(e.err.find("--opt"), std::string::npos) << e.err;
  }
}

// The ensemble's trajectory names its columns y0, y1, ... (not particles), whatever N.
TEST(TeachingCli, EnsembleTrajectoryColumns) {
  const auto file = std::filesystem::temp_directory_path() /
                    ("odestudy_ensemble_" + std::to_string(::getpid()) + ".csv");
  const auto o = run_cli(
      "run --problem rotating-field --set points=3 --integrator symplectic-euler --dt 0.1 "
      "--t-end 1 --trajectory " +
      file.string());
  ASSERT_EQ(o.code, 0) << o.err;
  std::ifstream in(file);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "t,y0,y1,y2,y3,y4,y5,energy");
  std::filesystem::remove(file);
  const auto bad = run_cli("run --problem rotating-field --set points=0 --integrator rk4 --dt 0.1");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("points"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace odestudy
