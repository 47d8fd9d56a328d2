// The command line as a user meets it: exit codes, one-line errors, JSON fields, no half-
// written files.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "cli_run.hpp"

namespace {

using Outcome = odestudy::testing::CliOutcome;

Outcome run(const std::string& args) {
  return odestudy::testing::run_cli(args);
}

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

TEST(Cli, ListJsonHasProblemsAndIntegrators) {
  Outcome o = run("list --json");
  ASSERT_EQ(o.code, 0) << o.err;
  auto j = nlohmann::json::parse(o.out);
  ASSERT_GE(j["problems"].size(), 3u);
  ASSERT_GE(j["integrators"].size(), 9u);
  for (const auto& p : j["problems"]) {
    for (const char* key : {"name", "kind", "parameters", "has_exact", "has_energy"})
      EXPECT_TRUE(p.contains(key)) << key;
  }
  for (const auto& i : j["integrators"])
    for (const char* key : {"name", "order", "family"}) EXPECT_TRUE(i.contains(key)) << key;
}

TEST(Cli, RunJsonReportsTrueNumbers) {
  Outcome o =
      run("run --problem exponential-decay --integrator explicit-euler --dt 0.1 "
          "--t-end 1 --json");
  ASSERT_EQ(o.code, 0) << o.err;
  auto j = nlohmann::json::parse(o.out);
  EXPECT_EQ(j["steps"], 10);
  EXPECT_EQ(j["rhs_evals"], 10);
  EXPECT_EQ(j["status"], "ok");
  // (1 - 0.1)^10 exactly, against exp(-1)
  EXPECT_NEAR(j["final_state"][0].get<double>(), std::pow(0.9, 10), 1e-15);
  const double err = std::abs(std::pow(0.9, 10) - std::exp(-1.0)) / (1 + std::exp(-1.0));
  EXPECT_NEAR(j["error"]["final"].get<double>(), err, 1e-15);
  for (const char* key : {"problem", "integrator", "parameters", "dt", "t_end", "steps",
                          "rhs_evals", "linear_iterations", "status", "message", "diverged_at",
                          "initial_state", "final_state", "error", "energy", "wall_seconds"})
    EXPECT_TRUE(j.contains(key)) << key;
}

TEST(Cli, DivergingRunExitsZeroWithStatusDiverged) {
  Outcome o =
      run("run --problem exponential-decay --integrator explicit-euler --set k=10 "
          "--dt 0.5 --t-end 1000 --json");
  ASSERT_EQ(o.code, 0) << o.err;
  auto j = nlohmann::json::parse(o.out);
  EXPECT_EQ(j["status"], "diverged");
  EXPECT_EQ(j["diverged_at"]["step"], 17);
}

TEST(Cli, BadInputIsExitTwoWithOneLineNamingTheFlag) {
  const std::string base = "run --problem damped-spring --integrator rk4 --t-end 1 ";
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"run --problem nope --integrator rk4 --dt 0.1", "--problem"},
      {"run --problem damped-spring --integrator nope --dt 0.1", "--integrator"},
      {base + "--dt abc", "--dt"},
      {base + "--dt nan", "--dt"},
      {base + "--dt -0.1", "--dt"},
      {base + "--dt 0", "--dt"},
      {base + "--dt 0.3", "not an integer"},
      {base + "--steps 99999999999999999999999", "--steps"},
      {base + "--steps 0", "--steps"},
      {base + "--dt 0.1 --set ks=-1", "ks"},
      {base + "--dt 0.1 --set nope=1", "nope"},
      {base + "--dt 0.1 --set ks", "name=value"},
      {base + "--dt 0.1 --set law=linear", "absolute, strain"},
      {base + "--dt 0.1 --rtol 1e-6", "rtol"},
      {base + "--dt 0.1 --trajectory /nonexistent/dir/t.csv", "--trajectory"},
      {"run --problem exponential-decay --integrator verlet --dt 0.1", "second-order"},
      {"convergence --problem nope", "--problem"},
      {base + "--dt 0.1 --steps 10", "exactly one of --dt and --steps"},
      {base, "--dt or --steps: rk4 takes fixed steps"},
      {base + "--steps 1000 --max-steps 100", "--max-steps 100"},
      {base + "--dt 1e-9", "exceed --max-steps"},
      {"--threads 0 " + base + "--dt 0.1", "--threads"},
      {"run --problem cloth --integrator rk4 --dt 0.1 --set n=100001", "[2, 100000]"},
      {"run --problem cloth --integrator rk4 --dt 0.1 --set n=20000", "MemAvailable"},
      {"run --problem cloth --integrator cvode-bdf --opt linear_solver=klu "
       "--opt preconditioner=cholmod",
       "linear_solver=spgmr"},
      {"run --problem exponential-decay --integrator cvode-bdf --opt linear_solver=spgmr "
       "--opt preconditioner=cholmod",
       "needs a mechanical system"},
  };
  for (const auto& [args, needle] : bad) {
    Outcome o = run(args);
    EXPECT_EQ(o.code, 2) << args << "\n" << o.err;
    EXPECT_EQ(lines(o.err), 1) << args << "\n" << o.err;
    EXPECT_NE(o.err.find(needle), std::string::npos) << args << "\n" << o.err;
    EXPECT_TRUE(o.out.empty()) << args;
  }
}

TEST(Cli, TrajectoryIsCompleteOrAbsent) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("odestudy_cli_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / "t.csv";
  Outcome bad =
      run("run --problem damped-spring --integrator rk4 --dt 0.3 --t-end 1 "
          "--trajectory " +
          file.string());
  EXPECT_EQ(bad.code, 2);
  EXPECT_TRUE(fs::is_empty(dir)) << "a rejected run left a file behind";
  Outcome ok =
      run("run --problem damped-spring --integrator rk4 --dt 0.01 --t-end 1 --every 10 "
          "--trajectory " +
          file.string());
  ASSERT_EQ(ok.code, 0) << ok.err;
  std::ifstream in(file);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("t,x0,y0,z0,x1,y1,z1,vx0", 0), 0u) << header;
  int rows = 0;
  for (std::string line; std::getline(in, line);) ++rows;
  EXPECT_EQ(rows, 11);  // t = 0, 0.1, ..., 1
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator{}), 1);
  fs::remove_all(dir);
}

TEST(Cli, HelpOnEverySubcommand) {
  for (const char* sub : {"list", "run", "convergence"}) {
    Outcome o = run(std::string(sub) + " --help");
    EXPECT_EQ(o.code, 0) << sub;
    EXPECT_NE(o.out.find("--json"), std::string::npos) << sub;
  }
}

}  // namespace
