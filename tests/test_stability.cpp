// Stability limits measured from every integrator's step() against theory (analysis/stability):
// a changed coefficient in any method moves one of these numbers far beyond its tolerance.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>

#include "cli_run.hpp"
#include "odestudy/analysis/spectrum.hpp"
#include "odestudy/analysis/stability.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

constexpr double kPi = std::numbers::pi;

// Every row that theory prices is pinned: unconditional to unconditional, a limit of 0 (which
// the finite measurement margin resolves to a small positive number) to below 1e-3, any other
// value to a relative 1e-9.
void expect_rows_match_theory(const std::vector<StabilityRow>& rows) {
  for (const StabilityRow& r : rows) {
    const std::string what = r.test + " " + r.integrator + ": " + r.quantity;
    if (r.theory_unconditional) {
      EXPECT_TRUE(r.unconditional) << what << " measured " << r.measured.value_or(NAN);
      continue;
    }
    if (!r.theory) continue;
    ASSERT_TRUE(r.measured.has_value()) << what << (r.unconditional ? " (unconditional)" : "");
    if (*r.theory == 0.0) {
      EXPECT_LT(std::abs(*r.measured), 1e-3) << what;
    } else {
      EXPECT_NEAR(*r.measured, *r.theory, 1e-9 * std::abs(*r.theory)) << what;
    }
  }
}

class PerMethod : public ::testing::TestWithParam<std::string> {
 protected:
  const IntegratorEntry& method() const { return *find_integrator(GetParam()); }
};

std::string method_name(const ::testing::TestParamInfo<std::string>& info) {
  std::string n = info.param;
  for (char& c : n)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return n;
}

INSTANTIATE_TEST_SUITE_P(AllMethods, PerMethod, ::testing::ValuesIn(integrator_names()),
                         method_name);

// Real and imaginary intervals, and R(z) on |z| <= 2, from one step on the linear field.
TEST_P(PerMethod, LinearFieldIntervalsMatchTheory) {
  const auto rows = stability_rows(StabilityTest::linear, method(), {});
  ASSERT_FALSE(rows.empty());
  if (rows.front().quantity == "n/a") {
    EXPECT_FALSE(rows.front().note.empty());
    return;
  }
  const StabilityTheory* theory = stability_theory(method().info.name);
  ASSERT_NE(theory, nullptr) << "a fixed-step first-order method without theory";
  expect_rows_match_theory(rows);
  for (const auto& r : rows)
    if (r.quantity.rfind("max |R", 0) == 0) {
      EXPECT_LT(*r.measured, 1e-12) << r.integrator;
    }
}

// The oscillator's largest stable omega h and its one-step map at omega h = 0.1, 0.5, 1.
TEST_P(PerMethod, OscillatorMapMatchesTheory) {
  const auto rows = stability_rows(StabilityTest::oscillator, method(), {});
  ASSERT_FALSE(rows.empty());
  if (rows.front().quantity == "n/a") {
    EXPECT_FALSE(rows.front().note.empty());
    return;
  }
  expect_rows_match_theory(rows);
}

// Oscillation and divergence onsets on y' = -k y, and overshoot and explosion of the
// over-damped spring, measured on runs of the driver.
TEST_P(PerMethod, LectureProblemOnsetsMatchTheory) {
  for (StabilityTest test : {StabilityTest::decay, StabilityTest::spring}) {
    const auto rows = stability_rows(test, method(), {});
    ASSERT_FALSE(rows.empty());
    expect_rows_match_theory(rows);
  }
}

TEST(Stability, NamedLimitsOfTheLecture) {
  const auto value = [](StabilityTest test, const char* method, const std::string& quantity) {
    for (const auto& r : stability_rows(test, *find_integrator(method), {}))
      if (r.quantity == quantity) return r.measured;
    return std::optional<double>();
  };
  // Explicit Euler on y' = -4 y oscillates from h = 1/k and diverges from h = 2/k.
  EXPECT_NEAR(*value(StabilityTest::decay, "explicit-euler", "dt (oscillation onset)"), 0.25, 1e-9);
  EXPECT_NEAR(*value(StabilityTest::decay, "explicit-euler", "dt (divergence onset)"), 0.5, 1e-9);
  // RK4's interval on the imaginary axis is 2 sqrt 2.
  EXPECT_NEAR(*value(StabilityTest::linear, "rk4", "imaginary-axis h*lambda"), 2 * std::sqrt(2.0),
              1e-10);
  EXPECT_NEAR(*value(StabilityTest::oscillator, "verlet", "omega*h"), 2.0, 1e-10);
  // The over-damped spring (zeta = 1.58): explicit Euler explodes at 2 / |s_fast|.
  const double s_fast = 5.0 + std::sqrt(15.0);
  EXPECT_NEAR(*value(StabilityTest::spring, "explicit-euler", "dt (explosion onset)"), 2 / s_fast,
              1e-9);
}

// Euler, midpoint and Heun spiral outward at every step size; no other method does.
TEST(Stability, RotatingFieldSpirals) {
  for (const auto& e : integrator_registry()) {
    const auto rows = stability_rows(StabilityTest::rotating, e, StabilityOptions{true, {}});
    if (rows.front().quantity == "n/a") continue;
    const bool outward_always =
        e.info.name == "explicit-euler" || e.info.name == "midpoint" || e.info.name == "heun";
    const StabilityRow& summary = rows.back();
    ASSERT_EQ(summary.quantity, "fraction of dt spiralling outward");
    EXPECT_EQ(*summary.measured == 1.0, outward_always) << e.info.name;
    if (summary.theory) {
      EXPECT_EQ(*summary.measured, *summary.theory) << e.info.name;
    }
    for (const auto& r : rows) {
      if (r.theory && std::abs(*r.theory) > 1e-9 && r.note.find("blew up") == std::string::npos) {
        EXPECT_NEAR(*r.measured, *r.theory, 1e-6 * std::abs(*r.theory)) << e.info.name;
      }
    }
  }
}

// The stability region of explicit Euler is the disc |1 + z| <= 1; of implicit Euler the
// outside of |1 - z| < 1.
TEST(Stability, RegionBoundaries) {
  const StabilityOptions quick{true, {}};
  const auto euler = stability_region(*find_integrator("explicit-euler"), quick);
  ASSERT_GE(euler.size(), 30u);
  for (const Complex& z : euler) EXPECT_NEAR(std::abs(1.0 + z), 1.0, 1e-10);
  const auto backward = stability_region(*find_integrator("implicit-euler"), quick);
  ASSERT_GE(backward.size(), 10u);
  for (const Complex& z : backward) EXPECT_NEAR(std::abs(1.0 - z), 1.0, 1e-10);
  EXPECT_TRUE(stability_region(*find_integrator("verlet"), quick).empty());
}

// A recurrence with hidden state: x_k of a 3x3 map with eigenvalues 0.5, 0.9 e^{+-i}.
TEST(Stability, RecurrenceRecoversHiddenEigenvalues) {
  Eigen::Matrix3d A;
  A << 0.9 * std::cos(1.0), -0.9 * std::sin(1.0), 0.3, 0.9 * std::sin(1.0), 0.9 * std::cos(1.0),
      0.1, 0.0, 0.0, 0.5;
  Eigen::Vector3d s(1.0, 0.2, 0.7);
  std::vector<Vec> observed;
  for (int k = 0; k < 12; ++k, s = A * s) observed.push_back(s.head<2>());  // z is hidden
  const auto fit = fit_recurrence(observed, 4);
  ASSERT_TRUE(fit.has_value());
  EXPECT_EQ(fit->degree, 3);
  EXPECT_NEAR(std::abs(fit->dominant() - std::polar(0.9, 1.0)), 0.0, 1e-10);
  EXPECT_NEAR(fit->spectral_radius(), 0.9, 1e-10);
  EXPECT_TRUE(fit->stable(kRecurrenceMargin));
}

TEST(Stability, ModeResponseOfImplicitEuler) {
  const double wh = 0.5;
  const ModeResponse r = mode_response(1.0 / Complex(1.0, -wh), wh);
  EXPECT_NEAR(r.spectral_radius, 1 / std::sqrt(1 + wh * wh), 1e-15);
  EXPECT_NEAR(r.frequency_ratio, std::atan(wh) / wh, 1e-15);
  const double decay = std::log(std::sqrt(1 + wh * wh));
  EXPECT_NEAR(r.damping_ratio, decay / std::hypot(decay, std::atan(wh)), 1e-15);
  EXPECT_NEAR(r.amplitude_ratio, std::exp(-decay * 2 * kPi / wh), 1e-15);
}

// The spectrum: omega_max of the single spring is sqrt(k / mu); of a cloth, Lanczos agrees
// with a dense eigensolver on the same matrix.
TEST(Spectrum, FastestModes) {
  auto spring = make_problem("damped-spring", {"kd=0.7"});
  const FastestMode s = fastest_mode(*spring);
  EXPECT_NEAR(s.omega, std::sqrt(10.0 / 0.5), 1e-12);
  EXPECT_NEAR(s.damping_rate, 2 * 0.7 / 1.0, 1e-12);  // kd / mu along the spring

  auto cloth = make_problem("cloth", {"n=6", "kd=0"});
  const FastestMode c = fastest_mode(*cloth);
  EXPECT_EQ(c.method, "Spectra SymEigsSolver");
  const MechanicalSystem& m = *cloth->mechanical();
  Vec x(m.dofs()), v(m.dofs());
  m.split(cloth->initial_state(), x, v);
  SpMat K;
  ASSERT_TRUE(m.force_jacobians(0.0, x, v, &K, nullptr, Stiffness::spring));
  const Vec w = m.inverse_mass().cwiseSqrt();
  const Eigen::MatrixXd S = -(w.asDiagonal() * Eigen::MatrixXd(K) * w.asDiagonal());
  const double dense = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(S).eigenvalues().maxCoeff();
  EXPECT_NEAR(c.omega, std::sqrt(dense), 1e-9 * c.omega);
  for (Eigen::Index i = 0; i < m.dofs(); ++i) {
    if (m.inverse_mass()[i] == 0.0) {
      EXPECT_EQ(c.shape[i], 0.0) << "the mode moves pinned DOF " << i;
    }
  }
}

// Generic in the mechanical system: on the undamped spring, linear while the stretch stays
// below l0 (spin = 0, stretch = 0.05), the bisected largest stable step of each explicit method
// sits at its prediction and scales as ks^(-1/2). The runs cover 200 periods at ks = 10, so
// that a slow growth (|R| - 1 ~ 1e-2) shows.
TEST(StepLimit, SpringScalesAsInverseRootOfStiffness) {
  StepLimitOptions o;
  o.t_end = 300.0;
  for (const char* name : {"symplectic-euler", "velocity-verlet", "rk4"}) {
    std::vector<double> ks, h;
    for (double k : {10.0, 40.0, 160.0}) {
      auto spring = make_problem("damped-spring",
                                 {"kd=0", "spin=0", "stretch=0.05", "ks=" + std::to_string(k)});
      const StepLimit limit = largest_stable_step(*spring, *find_integrator(name), o);
      ASSERT_TRUE(limit.measured && limit.predicted) << name << " " << limit.note;
      EXPECT_NEAR(*limit.measured / *limit.predicted, 1.0, 0.02) << name << " ks=" << k;
      ks.push_back(k);
      h.push_back(*limit.measured);
    }
    const double slope = std::log(h.back() / h.front()) / std::log(ks.back() / ks.front());
    EXPECT_NEAR(slope, -0.5, 0.03) << name;
  }
}

// The cloth: bisected limits within 10% of the spectral prediction, h_max ~ ks^(-1/2).
TEST(StepLimit, ClothRowsBesideThePrediction) {
  for (const char* name : {"symplectic-euler", "verlet"}) {
    const auto rows =
        stability_rows(StabilityTest::cloth, *find_integrator(name), StabilityOptions{true, {}});
    for (const auto& r : rows) {
      if (r.ratio) {
        EXPECT_NEAR(*r.ratio, 1.0, 0.1) << name << " " << r.quantity;
      }
      if (r.quantity == "exponent of dt_max in ks") {
        ASSERT_TRUE(r.measured.has_value());
        EXPECT_NEAR(*r.measured, -0.5, 0.05) << name;
        EXPECT_NEAR(*r.theory, -0.5, 1e-6) << name;
      }
    }
  }
  // Explicit Euler, whose imaginary interval is 0, is unstable on the undamped cloth at every
  // step and has a positive limit only with the dampers.
  for (const auto& r :
       stability_rows(StabilityTest::cloth, *find_integrator("explicit-euler"), {true, {}})) {
    const auto kd = std::find_if(r.parameters.begin(), r.parameters.end(),
                                 [](const auto& p) { return p.first == "kd"; });
    if (kd == r.parameters.end()) continue;
    ASSERT_TRUE(r.theory.has_value()) << r.quantity;
    if (kd->second == 0.0) {
      EXPECT_EQ(*r.theory, 0.0) << r.quantity;
    } else {
      ASSERT_TRUE(r.measured.has_value()) << r.quantity;
      EXPECT_NEAR(*r.measured / *r.theory, 1.0, 0.3) << r.quantity;
    }
  }
}

// The step-limit study is the cloth's only by its points: with points of its own on the
// undamped spring (ks = 10, 40, 160; the runs of the test above) and one damped point outside
// the fit, the rows name the reported parameters, sit at the prediction (within 2 %, as
// above), and the fitted exponent in ks is -1/2; the prediction's exponent is -1/2 to the
// rounding of omega_max. Implicit and adaptive methods get one n/a row.
TEST(StepLimit, StudyOfAnotherProblemWithItsOwnPoints) {
  StepLimitStudy study;
  study.test = StabilityTest::spring;
  study.problem = "damped-spring";
  study.reported = {"ks", "kd"};
  study.fits = {{"exponent of dt_max in ks", "ks", "slope of log dt_max vs log ks"}};
  study.options.t_end = 300.0;
  for (double k : {10.0, 40.0, 160.0})
    study.points.push_back({{"kd=0", "spin=0", "stretch=0.05", "ks=" + std::to_string(k)}, {0}});
  study.points.push_back({{"kd=0.5", "spin=0", "stretch=0.05"}, {}});
  const auto rows = step_limit_rows(study, *find_integrator("symplectic-euler"), {true, {}});
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0].quantity, "dt_max at ks=10, kd=0");
  EXPECT_EQ(rows[3].quantity, "dt_max at ks=10, kd=0.5");
  for (std::size_t i = 0; i < 4; ++i) {
    ASSERT_TRUE(rows[i].ratio.has_value()) << rows[i].note;
    EXPECT_NEAR(*rows[i].ratio, 1.0, 0.02) << rows[i].quantity;
    ASSERT_GE(rows[i].parameters.size(), 2u);
    EXPECT_EQ(rows[i].parameters[0].first, "ks");
    EXPECT_EQ(rows[i].parameters[1].first, "kd");
  }
  EXPECT_EQ(rows[4].quantity, "exponent of dt_max in ks");
  EXPECT_EQ(rows[4].parameters.front().second, 3.0) << "the damped point is outside the fit";
  ASSERT_TRUE(rows[4].measured && rows[4].theory);
  EXPECT_NEAR(*rows[4].measured, -0.5, 0.03);
  EXPECT_NEAR(*rows[4].theory, -0.5, 1e-9);
  for (const char* name : {"implicit-euler", "cvode-bdf"}) {
    const auto na = step_limit_rows(study, *find_integrator(name), {true, {}});
    ASSERT_EQ(na.size(), 1u) << name;
    EXPECT_EQ(na[0].quantity, "n/a") << name;
  }
}

// The JSON of every test for a few methods (one of each kind); the Slow variant runs them all.
void expect_stability_json(const std::string& args, std::size_t methods) {
  const auto o = testing::run_cli("stability --quick --json " + args);
  ASSERT_EQ(o.code, 0) << o.err;
  const auto j = nlohmann::json::parse(o.out);
  std::set<std::string> tests, integrators;
  for (const auto& r : j["rows"]) {
    for (const char* key :
         {"test", "integrator", "quantity", "measured", "theory", "unconditional", "parameters"})
      ASSERT_TRUE(r.contains(key)) << key;
    tests.insert(r["test"].get<std::string>());
    integrators.insert(r["integrator"].get<std::string>());
  }
  EXPECT_EQ(tests.size(), all_tests().size());
  EXPECT_EQ(integrators.size(), methods);
  ASSERT_FALSE(j["regions"].empty());
  for (const auto& region : j["regions"]) {
    ASSERT_FALSE(region["boundary"].empty());
    EXPECT_EQ(region["boundary"][0].size(), 2u);
  }
}

TEST(StabilityCli, JsonHasEveryRowWithTheoryBesideMeasurement) {
  expect_stability_json(
      "--integrator rk4 --integrator verlet --integrator implicit-euler --integrator cvode-bdf", 4);
}

TEST(StabilityCliSlow, JsonOfEveryIntegrator) {
  expect_stability_json("", integrator_names().size());
}

TEST(StabilityCli, BadTestIsExitTwoWithOneLine) {
  const auto o = testing::run_cli("stability --test wobble");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("--test"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("wobble"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("linear"), std::string::npos) << o.err;
  EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1);
  EXPECT_EQ(testing::run_cli("stability --integrator nope").code, 2);
}

}  // namespace
}  // namespace odestudy
