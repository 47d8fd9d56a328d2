// Faults the numerics raise, each provoked for real: the run ends with a status and a message
// that says what happened, the state is left where the code promises, and the sweep around
// the failing case goes on.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <regex>
#include <string>
#include <vector>

#include "cli_run.hpp"
#include "odestudy/analysis/convergence.hpp"
#include "odestudy/analysis/driver.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/sundials/cvode.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

using nlohmann::json;

json cli_json(const std::string& args) {
  const auto o = testing::run_cli(args + " --json");
  EXPECT_EQ(o.code, 0) << args << "\n" << o.err;
  return o.code == 0 ? json::parse(o.out) : json();
}

bool contains(const std::string& text, const std::string& needle) {
  return text.find(needle) != std::string::npos;
}

// The number that follows `label` in text (e.g. "|dz| = 1.2e-3"), NaN when absent.
double number_after(const std::string& text, const std::string& label) {
  const auto at = text.find(label);
  if (at == std::string::npos) return std::nan("");
  return std::stod(text.substr(at + label.size()));
}

// The message of a run that must have ended with `status`; it must start with `prefix`.
std::string run_message(const json& run, const std::string& status, const std::string& prefix) {
  EXPECT_EQ(run["status"], status) << run["message"];
  const std::string message = run["message"].is_string() ? run["message"].get<std::string>() : "";
  EXPECT_EQ(message.rfind(prefix, 0), 0u) << message;
  return message;
}

// The entry with some options always set to the given values (over what the caller passes),
// so that a library sweep runs the method with them.
IntegratorEntry with_options(const IntegratorEntry& base,
                             std::vector<std::pair<std::string, std::string>> options) {
  IntegratorEntry e = base;
  e.make = [&base, options](const Parameters& given) {
    Parameters o = given;
    for (const auto& [name, value] : options) o.set(name, value);
    return base.make(o);
  };
  return e;
}

const json& row_of(const json& convergence, const std::string& integrator) {
  for (const auto& row : convergence["rows"])
    if (row["integrator"] == integrator) return row;
  static const json none;
  ADD_FAILURE() << "no row for " << integrator;
  return none;
}

// ---------------------------------------------------------------------------------------------
// A step that goes non-finite.

// y' = -k y from y0 = 1e300 with k = 1e9: the first evaluation of f is -k y0 = -1e309, beyond
// the largest double (1.8e308), so explicit Euler's first step gives -inf. The blow-up bound
// 1e10 |y0| is itself infinite here, so only the finiteness test can catch it: step 1, t = h.
TEST(Faults, NonFiniteStepIsDivergedAtItsStep) {
  auto decay = make_problem("exponential-decay", {"k=1e9", "y0=1e300"});
  auto euler = make_integrator("explicit-euler");
  const RunResult r = integrate(*decay, *euler, RunSpec{0.0, 1.0, 20});  // h = 0.05
  EXPECT_EQ(r.status, RunStatus::diverged);
  ASSERT_TRUE(r.diverged_step.has_value());
  EXPECT_EQ(*r.diverged_step, 1);
  EXPECT_DOUBLE_EQ(r.diverged_t, 0.05);
  EXPECT_EQ(r.steps_done, 1);
  EXPECT_EQ(r.message, "state became non-finite at step 1 (t = 0.05)");
  EXPECT_FALSE(r.y_final.allFinite());
}

// The convergence sweep goes on past runs that overflow. With k = 100 and y0 = 1e300, RK4 is
// unstable for k h > 2.785, that is for the coarse steps h = 4/16 .. 4/128 of the audit: those
// grow by |R(-k h)| > 1 per step until a stage overflows, and are marked diverged with the
// step and left out; from h = 4/256 on the runs are measured and give the order 4. Implicit
// Euler, A-stable, in the same sweep has no such gap.
TEST(Faults, NonFiniteRunsLeaveAGapInTheStepSweep) {
  const std::string sweep =
      "convergence --problem exponential-decay --set k=100 --set y0=1e300 --integrator rk4 "
      "--integrator implicit-euler";
  const json c = cli_json(sweep);
  ASSERT_EQ(c["rows"].size(), 2u);
  const json& rk4 = row_of(c, "rk4");
  EXPECT_EQ(rk4["status"], "ok");
  EXPECT_EQ(rk4["verdict"], "agrees") << rk4["reason"];
  const std::regex non_finite(R"(state became non-finite at step [0-9]+ \(t = [0-9.]+\))");
  for (const auto& pt : rk4["points"]) {
    const bool unstable = 100.0 * pt["dt"].get<double>() > 2.785;
    EXPECT_EQ(pt["status"], unstable ? "diverged" : "ok") << pt["dt"];
    if (unstable) {
      EXPECT_TRUE(std::regex_match(pt["note"].get<std::string>(), non_finite)) << pt["note"];
      EXPECT_FALSE(pt["used"].get<bool>());
    }
  }
  for (const auto& pt : row_of(c, "implicit-euler")["points"])
    EXPECT_EQ(pt["status"], "ok") << pt["dt"] << pt["note"];
  // The table lists the gap below the rows.
  const auto text = testing::run_cli(sweep);
  EXPECT_TRUE(contains(text.out,
                       "Runs that did not finish (left out of the fits):\n  rk4 on "
                       "exponential-decay, h = 0.25: diverged: state became non-finite at step "))
      << text.out;
}

// ---------------------------------------------------------------------------------------------
// CVODE's step limit.

std::vector<double> state_of(const json& array) {
  std::vector<double> v;
  for (const auto& x : array) v.push_back(x.is_number() ? x.get<double>() : std::nan(""));
  return v;
}

// mxstep: five internal steps cannot cross an output interval of 1 s from CVODE's tiny
// first step. The run fails at step 1 with CVODE's flag and its own explanation, and the
// state is the initial one (a failed step leaves y alone).
TEST(Faults, CvodeStepLimitIsAFailedRunNamingTheFlag) {
  const json j = cli_json(
      "run --problem damped-spring --integrator cvode-bdf --opt max_steps=5 --dt 1 --t-end 5");
  const std::string message = run_message(
      j, "failed", "step 1 at t = 0: solver-error: CVode failed: CV_TOO_MUCH_WORK (-1)");
  EXPECT_TRUE(contains(message, "mxstep steps taken before reaching tout")) << message;
  EXPECT_EQ(j["steps_done"], 0);
  EXPECT_EQ(state_of(j["final_state"]), state_of(j["initial_state"]));
}

// The tolerance sweep of the convergence audit with a step limit: measured first without
// one, each rtol needs some largest number of internal steps per output interval; with the
// limit set to the median of those, exactly the points that need more fail with the flag,
// and the others are still measured.
TEST(Faults, CvodeStepLimitLeavesAGapInTheToleranceSweep) {
  auto spring = make_problem("damped-spring");
  ConvergenceOptions o;
  o.t_end = 5.0;
  const AuditReference a = audit_reference(*spring, o);
  std::vector<long> needed;
  for (double rtol : o.rtols) {
    Parameters options(cvode_bdf_entry().options);
    options.set_value("rtol", rtol);
    options.set_value("atol", rtol * 1e-3);  // as the audit does
    auto m = cvode_bdf_entry().make(options);
    auto& cvode = dynamic_cast<CvodeIntegrator&>(*m);
    long most = 0, before = 0;
    const RunResult r =
        integrate(*spring, *m, RunSpec{0.0, a.t_end, o.samples}, [&](long, double, const Vec&) {
          const long now = cvode.solver_counters().steps;
          most = std::max(most, now - before);
          before = now;
        });
    ASSERT_EQ(r.status, RunStatus::ok) << r.message;
    needed.push_back(most);
  }
  std::vector<long> sorted = needed;
  std::sort(sorted.begin(), sorted.end());
  const long limit = sorted[sorted.size() / 2];
  ASSERT_LT(sorted.front(), limit);  // the sweep has points on both sides

  const IntegratorEntry limited =
      with_options(cvode_bdf_entry(), {{"max_steps", std::to_string(limit)}});
  const ConvergenceRow row = audit_convergence(*spring, limited, a, o);
  EXPECT_EQ(row.status, "ok");
  ASSERT_EQ(row.points.size(), o.rtols.size());
  for (std::size_t i = 0; i < needed.size(); ++i) {
    const ConvergencePoint& pt = row.points[i];
    if (needed[i] > limit) {
      EXPECT_EQ(pt.status, RunStatus::failed) << "rtol " << pt.rtol;
      EXPECT_TRUE(contains(pt.note, "CV_TOO_MUCH_WORK")) << pt.note;
      EXPECT_FALSE(pt.used);
    } else {
      EXPECT_EQ(pt.status, RunStatus::ok) << "rtol " << pt.rtol << ": " << pt.note;
      EXPECT_GT(pt.error_max, 0.0);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// CVODE's error test, failing repeatedly.

// y' = 0 for t < 1/2, y' = J after; y(0) = 1, exact y = 1 + J max(0, t - 1/2). A step of size
// h across the jump has a local error estimate of order J h / 2 against the weight
// rtol (1 + J h) + atol, about 1 / (2 rtol) once J h >> 1: the error test cannot pass at any
// step with J h >> 1.
class Jump final : public Problem {
 public:
  explicit Jump(double jump) : Problem(Parameters(std::vector<ParameterSpec>{})), jump_(jump) {}
  std::string_view name() const override { return "jump"; }
  Vec initial_state() const override { return Vec::Ones(1); }
  double default_t_end() const override { return 1.0; }
  std::optional<Vec> exact(double t) const override {
    return Vec::Constant(1, 1.0 + jump_ * std::max(0.0, t - 0.5));
  }

 protected:
  void eval_rhs(double t, CRef, VRef dydt) const override { dydt[0] = t < 0.5 ? 0.0 : jump_; }

 private:
  double jump_;
};

// J = 1e9 and a smallest step of 1e-6 (J h = 1e3): CVODE shrinks h to the minimum at the jump
// and fails its error test there, CV_ERR_FAILURE. With J = 1e12 and no minimum it shrinks h
// below the spacing of the doubles at t = 1/2, where t + h = t and f is still 0, and spends
// its step limit there: CV_TOO_MUCH_WORK at t = 0.5. (Both keep 1 + J/2 below the blow-up
// bound 1e10 of a finished run.) Either way the run fails in the step whose CVODE call
// reaches the jump, the state stays the last good one (1, exactly: y' = 0 before), and the
// message names the flag and CVODE's explanation.
TEST(Faults, CvodeErrorTestFailingAtAJumpIsAFailedRun) {
  struct Case {
    double jump;
    const char* min_step;
    const char* flag;
    const char* explanation;
  };
  for (const Case& c : {Case{1e9, "1e-6", "CV_ERR_FAILURE (-3)",
                             "the error test failed repeatedly or with |h| = hmin"},
                        Case{1e12, "0", "CV_TOO_MUCH_WORK (-1)",
                             "At t = 0.5, mxstep steps taken before reaching tout"}}) {
    SCOPED_TRACE(c.min_step);
    const Jump p(c.jump);
    Parameters o(cvode_bdf_entry().options);
    o.set("min_step", c.min_step);
    auto m = cvode_bdf_entry().make(o);
    const RunResult r = integrate(p, *m, RunSpec{0.0, 1.0, 10});
    EXPECT_EQ(r.status, RunStatus::failed);
    EXPECT_LE(r.steps_done, 5);  // 0.1 r.steps_done <= 0.5
    EXPECT_EQ(r.message.rfind(fmt::format("step {} at t = {:g}: solver-error: CVode failed: {}",
                                          r.steps_done + 1, 0.1 * r.steps_done, c.flag),
                              0),
              0u)
        << r.message;
    EXPECT_TRUE(contains(r.message, c.explanation)) << r.message;
    EXPECT_EQ(r.y_final, Vec::Ones(1));
    EXPECT_GE(dynamic_cast<CvodeIntegrator&>(*m).solver_counters().error_test_failures, 1);
  }
}

// The tolerance sweep with the minimum step: every rtol fails its error test at the jump (J h
// >> 1 whatever rtol), each point says so, and the row ends inconclusive; rk4 in the same
// sweep is measured as usual.
TEST(Faults, CvodeErrorTestFailuresLeaveTheToleranceSweepInconclusive) {
  const Jump p(1e9);
  ConvergenceOptions o;
  o.t_end = 1.0;
  o.refinements = 6;
  const AuditReference a = audit_reference(p, o);
  const ConvergenceRow cvode =
      audit_convergence(p, with_options(cvode_bdf_entry(), {{"min_step", "1e-6"}}), a, o);
  EXPECT_EQ(cvode.status, "ok");
  EXPECT_EQ(cvode.verdict, "inconclusive");
  ASSERT_EQ(cvode.points.size(), o.rtols.size());
  for (const auto& pt : cvode.points) {
    EXPECT_EQ(pt.status, RunStatus::failed) << pt.rtol;
    EXPECT_TRUE(contains(pt.note, "CV_ERR_FAILURE")) << pt.note;
  }
  const ConvergenceRow rk4 = audit_convergence(p, *find_integrator("rk4"), a, o);
  EXPECT_EQ(rk4.status, "ok");
  ASSERT_GE(rk4.points.size(), 6u);
  for (const auto& pt : rk4.points) EXPECT_EQ(pt.status, RunStatus::ok) << pt.dt << pt.note;
}

// ---------------------------------------------------------------------------------------------
// Newton that does not converge.

// The default cloth at h = 0.1 s: h omega_max = 207, and the stage equation of implicit
// Euler is far from its linearization at the old state; plain Newton (no globalization)
// wanders for its 20 iterations. The message gives the last update and the bound it failed,
// and the residual.
TEST(Faults, NewtonThatDoesNotConvergeIsANewtonFailure) {
  const json j = cli_json(
      "run --problem cloth --integrator implicit-euler --dt 0.1 --t-end 1 --opt "
      "newton_line_search=none --opt newton_max=20");
  const std::string message =
      run_message(j, "failed",
                  "step 1 at t = 0: newton-failed: Newton did not converge in 20 "
                  "iterations: the last update |dz|_inf = ");
  const double update = number_after(message, "|dz|_inf = ");
  const double bound = number_after(message, "newton_tol (1 + |z|_inf) = ");
  const double residual = number_after(message, "|G(z)|_inf = ");
  EXPECT_GT(update, bound) << message;
  EXPECT_GT(bound, 1e-10) << message;  // newton_tol = 1e-10 times 1 + |z| >= 1
  EXPECT_GT(residual, 0.0) << message;
  EXPECT_EQ(j["steps_done"], 0);
  EXPECT_EQ(state_of(j["final_state"]), state_of(j["initial_state"]));
}

// Implicit midpoint with plain Newton (newton_line_search=none, the old cap of 20; the
// default descent on the incremental potential converges here) at h = 0.05 s gets through 8
// steps and fails in the 9th: the run's final state is the state after step 8, bit for bit
// (a failed step leaves y alone).
TEST(Faults, NewtonFailureKeepsTheLastGoodState) {
  const std::string base =
      "run --problem cloth --integrator implicit-midpoint --dt 0.05 --opt "
      "newton_line_search=none --opt newton_max=20 ";
  const json failed = cli_json(base + "--t-end 1");
  const std::string message =
      run_message(failed, "failed", "step 9 at t = 0.4: newton-failed: Newton did not converge");
  EXPECT_EQ(failed["steps_done"], 8);
  const json eight = cli_json(base + "--t-end 0.4");
  ASSERT_EQ(eight["status"], "ok") << eight["message"];
  EXPECT_EQ(state_of(failed["final_state"]), state_of(eight["final_state"]));
}

// implicit-euler with plain Newton and the old cap of 20 iterations as its defaults (the
// default descent on the incremental potential converges where these tests need a failure).
IntegratorEntry plain_newton(const std::string& method) {
  IntegratorEntry e = *find_integrator(method);
  for (ParameterSpec& spec : e.options) {
    if (spec.name == "newton_line_search") {
      const auto none = std::find(spec.choices.begin(), spec.choices.end(), "none");
      spec.default_value = static_cast<double>(none - spec.choices.begin());
    }
    if (spec.name == "newton_max") spec.default_value = 20;
  }
  return e;
}

// The step sweep of the convergence audit on the default cloth over 0.1 s from h = 0.1 s,
// plain Newton: the coarsest point fails in Newton, is marked so and left out; the finer ones
// are measured.
TEST(Faults, NewtonFailureLeavesAGapInTheStepSweep) {
  auto cloth = make_problem("cloth");
  ConvergenceOptions o;
  o.t_end = 0.1;
  o.samples = 1;
  o.n0 = 1;
  o.refinements = o.max_refinements = 6;
  const AuditReference a = audit_reference(*cloth, o);
  const ConvergenceRow row = audit_convergence(*cloth, plain_newton("implicit-euler"), a, o);
  EXPECT_EQ(row.status, "ok");
  ASSERT_EQ(row.points.size(), 6u);
  EXPECT_EQ(row.points[0].status, RunStatus::failed);
  EXPECT_TRUE(contains(row.points[0].note, "newton-failed: Newton did not converge"))
      << row.points[0].note;
  EXPECT_FALSE(row.points[0].used);
  for (std::size_t i = 1; i < row.points.size(); ++i)
    EXPECT_EQ(row.points[i].status, RunStatus::ok)
        << row.points[i].dt << ": " << row.points[i].note;
}

// ---------------------------------------------------------------------------------------------
// CG on an indefinite matrix.

// A cloth released compressed (prestretch = -0.2: every rest length 1.25 times the initial
// length) has a negative transverse stiffness k (1 - l0/L) = -k/4 in every spring. With
// definite=false, A = M - h^2 K restricted to the out-of-plane displacements is
// m I - (h^2/4) L_k, L_k the springs' weighted graph Laplacian, whose largest eigenvalue is
// at least the largest weighted degree, 4 ks_structural = 4e4 N/m: at h = 0.01 s
// (h^2/4) 4e4 = 1 N/m exceeds m = 0.01 kg a hundredfold, A is indefinite and even has
// negative diagonal entries.
TEST(Faults, CgOnAnIndefiniteMatrixIsALinearSolveFailure) {
  const std::string base =
      "run --problem cloth --set prestretch=-0.2 --integrator implicit-euler-cg --dt 0.01 "
      "--t-end 0.1 --opt definite=false ";
  const json free = cli_json(base + "--opt matrix_free=true");
  const std::string message =
      run_message(free, "failed",
                  "step 1 at t = 0: linear-solve-failed: implicit-euler-cg: CG found "
                  "p^T A p = ");
  EXPECT_LT(number_after(message, "p^T A p = "), 0.0) << message;
  EXPECT_TRUE(contains(message, "not positive definite; use definite=true or a smaller h"));
  EXPECT_EQ(free["steps_done"], 0);
  EXPECT_EQ(state_of(free["final_state"]), state_of(free["initial_state"]));

  const json assembled = cli_json(base + "--opt matrix_free=false");
  EXPECT_EQ(assembled["status"], "failed");
  const std::string diagonal = assembled["message"];
  EXPECT_TRUE(contains(diagonal,
                       "linear-solve-failed: implicit-euler-cg: the system matrix is "
                       "not positive definite (diagonal entry "))
      << diagonal;
  EXPECT_LT(number_after(diagonal.substr(diagonal.find(" is ", diagonal.find("entry"))), " is "),
            0.0)
      << diagonal;

  const json definite = cli_json(
      "run --problem cloth --set prestretch=-0.2 --integrator implicit-euler-cg --dt 0.01 "
      "--t-end 0.1 --opt definite=true --opt matrix_free=true");
  EXPECT_EQ(definite["status"], "ok") << definite["message"];
}

// The convergence audit of the same method on the audit's small compressed cloth: the
// coarse steps meet the indefinite matrix and are marked failed with CG's message; the
// refinement goes on past them.
TEST(Faults, IndefiniteCgLeavesAGapInTheStepSweep) {
  auto cloth = make_problem("cloth", {"n=4", "prestretch=-0.2"});
  ConvergenceOptions o;
  o.t_end = 0.05;
  o.refinements = o.max_refinements = 6;
  const AuditReference a = audit_reference(*cloth, o);
  const IntegratorEntry indefinite = with_options(*find_integrator("implicit-euler-cg"),
                                                  {{"definite", "false"}, {"matrix_free", "true"}});
  const ConvergenceRow row = audit_convergence(*cloth, indefinite, a, o);
  EXPECT_EQ(row.status, "ok");
  ASSERT_EQ(row.points.size(), 6u);
  EXPECT_EQ(row.points.front().status, RunStatus::failed);
  EXPECT_TRUE(contains(row.points.front().note, "p^T A p")) << row.points.front().note;
  EXPECT_EQ(row.points.back().status, RunStatus::ok) << row.points.back().note;
}

// ---------------------------------------------------------------------------------------------
// A cloth too stiff for every explicit method.

// ks = 1e20 N/m for every spring and prestretch = 0.01: at t = 0 an edge particle of the
// 10 x 10 cloth (m = 0.01 kg, s = 1/9 m) is pulled inward by its structural spring alone with
// ks (L - l0) = ks s 0.01/1.01 = 1.1e16 N, a0 >= 1.1e18 m/s^2. Every explicit method's first
// step uses that force: the velocity after one step of h = 1e-3 s is at least of order
// h a0 = 1e15 m/s (Euler, symplectic Euler, the Runge-Kutta methods, velocity Verlet), the
// position of position Verlet moves by h^2 a0 / 2 >= 5e11 m, both far beyond the blow-up
// bound 1e10 max(1, |y0|) = 1e10: diverged at step 1, t = h. The implicit CG methods solve
// (M - h^2 K) dv = ... with the stiffness in the matrix and stay bounded.
TEST(Faults, TooStiffClothDivergesAtStepOneForEveryExplicitMethod) {
  const std::string cloth =
      "run --problem cloth --set ks_structural=1e20 --set ks_shear=1e20 --set ks_bend=1e20 "
      "--set prestretch=0.01 --dt 1e-3 --t-end 0.01 --integrator ";
  for (const char* method : {"explicit-euler", "midpoint", "heun", "rk4", "symplectic-euler",
                             "verlet", "velocity-verlet"}) {
    SCOPED_TRACE(method);
    const json j = cli_json(cloth + method);
    const std::string message =
        run_message(j, "diverged", "state blew up at step 1 (t = 0.001): |y|_inf = ");
    EXPECT_EQ(j["diverged_at"]["step"], 1);
    EXPECT_DOUBLE_EQ(j["diverged_at"]["t"].get<double>(), 1e-3);
    EXPECT_GT(number_after(message, "|y|_inf = "), 1e10) << message;
  }
  for (const char* method : {"implicit-euler-cg", "baraff-witkin"}) {
    const json j = cli_json(cloth + method);
    EXPECT_EQ(j["status"], "ok") << method << ": " << j["message"];
    EXPECT_EQ(j["steps_done"], 10);
    double largest = 0.0;
    for (double x : state_of(j["final_state"])) largest = std::max(largest, std::abs(x));
    EXPECT_LT(largest, 10.0) << method;  // positions within the cloth's size, slow velocities
  }
}

// ---------------------------------------------------------------------------------------------
// An obstacle penetrated deeply.

// The free cloth falls 0.2 m onto the default sphere (radius 0.3 m, penalty k = 1e4 N/m). At
// h = 1e-3 s the penalty stops it: if all the kinetic energy of the whole cloth at impact,
// M g 0.2 = 1.96 J, went into one particle's contact spring, the depth would be
// sqrt(2 1.96 / 1e4) = 0.020 m, below the limit of a tenth of the radius, 0.03 m. At
// h = 0.1 s a particle covers 0.2 m in the step that reaches the sphere, with the contact
// force evaluated before it (outside, zero): it lands deep inside. The run still ends ok,
// and its message says how deep, when, and against which limit.
TEST(Faults, DeepPenetrationIsReportedWithTheLimit) {
  const std::string fall =
      "run --problem cloth --set pinned=none --set obstacle=sphere --integrator "
      "implicit-euler-cg --t-end 0.5 ";
  const json deep = cli_json(fall + "--dt 0.1");
  const std::string message = run_message(deep, "ok", "deep penetration: a particle sank ");
  ASSERT_TRUE(deep["max_penetration"].is_number());
  EXPECT_GT(deep["max_penetration"].get<double>(), 0.03);
  EXPECT_EQ(deep["deep_penetration"], true);
  EXPECT_EQ(deep["penetration_limit"], 0.03);
  EXPECT_NEAR(number_after(message, "sank "), deep["max_penetration"].get<double>(), 1e-3)
      << message;
  EXPECT_TRUE(contains(message, "more than 0.03 m (a tenth of the sphere radius 0.3 m)"))
      << message;
  EXPECT_TRUE(std::regex_search(message, std::regex(R"(at step [1-5] \(t = 0\.[1-5]\))")))
      << message;

  const json resolved = cli_json(fall + "--dt 1e-3");
  EXPECT_EQ(resolved["status"], "ok");
  EXPECT_EQ(resolved["message"], "");
  EXPECT_EQ(resolved["deep_penetration"], false);
  EXPECT_GT(resolved["max_penetration"].get<double>(), 0.0) << "the cloth must reach the sphere";
  EXPECT_LT(resolved["max_penetration"].get<double>(), 0.020);
}

}  // namespace
}  // namespace odestudy
