// What `odestudy run` says about a run: the energy worded as a change where the problem
// dissipates and as an error where it should be conserved or is known exactly, and the default
// of an adaptive integrator without --dt or --steps (one output interval).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <string>

#include "cli_run.hpp"

namespace {

using odestudy::testing::run_cli;

nlohmann::json run_json(const std::string& args) {
  const auto o = run_cli("run " + args + " --json");
  EXPECT_EQ(o.code, 0) << args << "\n" << o.err;
  return nlohmann::json::parse(o.out);
}

// The line of the text output that starts with `prefix` (after the indentation).
std::string line_of(const std::string& out, const std::string& prefix) {
  const auto at = out.find("  " + prefix);
  if (at == std::string::npos) return "";
  return out.substr(at, out.find('\n', at) - at);
}

// The damped spring with its defaults (kd = 0.5, spin = 0.5: no exact solution) loses 85 % of
// its energy to the damper over t = 5. That is the change, not an error: the text says so and
// the JSON has no energy error (nothing to measure it against).
TEST(CliRun, DissipativeEnergyIsWordedAsItsChange) {
  const std::string args = "--problem damped-spring --integrator rk4 --steps 500";
  const auto o = run_cli("run " + args);
  ASSERT_EQ(o.code, 0) << o.err;
  const std::string energy = line_of(o.out, "energy ");
  EXPECT_NE(energy.find(", change -"), std::string::npos) << energy;
  EXPECT_NE(energy.find(" % (damped: a physical loss)"), std::string::npos) << energy;
  EXPECT_EQ(energy.find("error"), std::string::npos) << energy;
  EXPECT_EQ(line_of(o.out, "energy error"), "");

  const auto e = run_json(args)["energy"];
  EXPECT_EQ(e["dissipative"], true);
  EXPECT_TRUE(e["max_relative_error"].is_null());
  EXPECT_TRUE(e["against"].is_null());
  const double e0 = e["initial"].get<double>(), e1 = e["final"].get<double>();
  EXPECT_EQ(e["change"].get<double>(), e1 - e0);
  EXPECT_EQ(e["relative_change"].get<double>(), (e1 - e0) / std::abs(e0));
}

// Without the damper the spring conserves its energy: the deviation from E0 is the error.
TEST(CliRun, ConservativeEnergyDeviationIsAnError) {
  const std::string args = "--problem damped-spring --set kd=0 --integrator rk4 --steps 500";
  const auto o = run_cli("run " + args);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(line_of(o.out, "energy ").find("max relative error"), std::string::npos) << o.out;

  const auto e = run_json(args)["energy"];
  EXPECT_EQ(e["dissipative"], false);
  EXPECT_EQ(e["against"], "initial");
  // The maximum over all steps includes the last one.
  EXPECT_GE(e["max_relative_error"].get<double>(), std::abs(e["relative_change"].get<double>()));
  EXPECT_GT(e["max_relative_error"].get<double>(), 0.0);
}

// With spin = 0 the damped spring has an exact solution, hence an exact energy: the error is
// measured against it and is rk4's (order 4: halving h divides it by 16, log2 of the ratio
// within 0.15 of 4), while the change is the physics' (the same at both steps to the error).
TEST(CliRun, DissipativeEnergyErrorIsAgainstTheExactEnergy) {
  const std::string args = "--problem damped-spring --set spin=0 --integrator rk4 --steps ";
  const auto o = run_cli("run " + args + "500");
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(line_of(o.out, "energy error").find("against the exact solution's energy"),
            std::string::npos)
      << o.out;

  const auto coarse = run_json(args + "500")["energy"], fine = run_json(args + "1000")["energy"];
  for (const auto& e : {coarse, fine}) {
    EXPECT_EQ(e["dissipative"], true);
    EXPECT_EQ(e["against"], "exact");
  }
  const double order = std::log2(coarse["max_relative_error"].get<double>() /
                                 fine["max_relative_error"].get<double>());
  EXPECT_NEAR(order, 4.0, 0.15);
  EXPECT_NEAR(coarse["relative_change"].get<double>(), fine["relative_change"].get<double>(),
              2.0 * coarse["max_relative_error"].get<double>());
  EXPECT_LT(coarse["relative_change"].get<double>(), -0.99);
}

// An adaptive integrator without --dt or --steps reports the state at t_end: exactly the run
// with --steps 1, and the text says that it is one output interval.
TEST(CliRun, AdaptiveIntegratorDefaultsToOneOutputInterval) {
  const std::string args = "--problem damped-spring --integrator cvode-bdf --t-end 3";
  auto by_default = run_json(args), one = run_json(args + " --steps 1");
  EXPECT_EQ(by_default["steps"], 1);
  EXPECT_EQ(by_default["dt"], 3.0);
  for (auto* j : {&by_default, &one}) j->erase("wall_seconds");
  EXPECT_EQ(by_default, one);

  const auto o = run_cli("run " + args);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.out.find("cvode-bdf on damped-spring: 1 output interval of 3 to t = 3"),
            std::string::npos)
      << o.out;
  const auto help = run_cli("run --help");
  EXPECT_NE(help.out.find("default 1 (the state at t_end only)"), std::string::npos);
}

}  // namespace
