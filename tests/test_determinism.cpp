// The same command gives the same bytes, timings aside: run twice with one kernel thread,
// twice with two, and all four outputs (stdout and the trajectory files) agree byte for byte
// once the wall-clock fields are blanked. The cloth has 60 x 60 particles, 21002 springs, so
// that its kernels really split the springs between the threads
// (problems/network/spring_network.cpp runs them in parallel from 16384 springs) and the CG
// products are Eigen's parallel ones.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <string>

#include "cli_run.hpp"
#include "odestudy/analysis/driver.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/network/parallel.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

namespace fs = std::filesystem;

// The fields whose values are wall-clock times: every key ending in "seconds".
const std::regex kTiming(R"re(("[a-z_]*seconds"\s*:\s*)[-+0-9.eE]+)re");

struct Output {
  std::string stdout_text;  // timings blanked
  std::string trajectory;   // the --trajectory file, if any
  long timings = 0;         // how many timing fields were blanked
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

Output run_once(int threads, const std::string& args, bool with_trajectory) {
  const fs::path csv =
      fs::temp_directory_path() / ("odestudy_determinism_" + std::to_string(::getpid()) + ".csv");
  fs::remove(csv);
  const std::string command = "--threads " + std::to_string(threads) + " " + args +
                              (with_trajectory ? " --trajectory " + csv.string() : "");
  const auto o = testing::run_cli(command);
  EXPECT_EQ(o.code, 0) << command << "\n" << o.err;
  Output out;
  out.timings = std::distance(std::sregex_iterator(o.out.begin(), o.out.end(), kTiming),
                              std::sregex_iterator());
  out.stdout_text = std::regex_replace(o.out, kTiming, "$1<time>");
  if (with_trajectory) {
    out.trajectory = slurp(csv);
    fs::remove(csv);
  }
  return out;
}

// Runs args four times (1, 1, 2, 2 threads) and compares every output with the first.
void expect_deterministic(const std::string& args, bool with_trajectory, long timings) {
  const Output first = run_once(1, args, with_trajectory);
  ASSERT_FALSE(first.stdout_text.empty()) << args;
  EXPECT_EQ(first.timings, timings) << args;
  if (with_trajectory) {
    EXPECT_GT(first.trajectory.size(), 1000u) << args;
  }
  for (int threads : {1, 2, 2}) {
    const Output again = run_once(threads, args, with_trajectory);
    // Not EXPECT_EQ on the texts: a mismatch would print megabytes.
    EXPECT_TRUE(again.stdout_text == first.stdout_text)
        << args << " with " << threads << " threads: stdout differs";
    EXPECT_TRUE(again.trajectory == first.trajectory)
        << args << " with " << threads << " threads: trajectory differs";
  }
}

TEST(Determinism, ExplicitClothRunIsByteIdenticalOnOneAndTwoThreads) {
  expect_deterministic(
      "run --problem cloth --set n=60 --integrator symplectic-euler --dt 1e-4 --t-end 1e-3 "
      "--every 2 --json",
      true, 1);
}

// Matrix-free: the cloth's parallel K p kernel inside CG (the library test below runs the
// assembled matrix and Eigen's parallel product).
TEST(Determinism, ImplicitCgClothRunIsByteIdenticalOnOneAndTwoThreads) {
  expect_deterministic(
      "run --problem cloth --set n=60 --integrator implicit-euler-cg --opt matrix_free=true "
      "--dt 1e-3 --t-end 2e-3 --json",
      true, 1);
}

TEST(Determinism, ConvergenceSweepIsByteIdenticalOnOneAndTwoThreads) {
  expect_deterministic(
      "convergence --problem damped-spring --integrator rk4 --integrator implicit-euler "
      "--integrator cvode-bdf --quick --json",
      false, 0);
}

// The same through the library: integrate() with set_kernel_threads(1) and (2) gives the
// same final state bit for bit and the same counters.
TEST(Determinism, LibraryClothRunsAgreeBitwiseOnOneAndTwoThreads) {
  auto cloth = make_problem("cloth", {"n=60"});
  struct Case {
    const char* method;
    RunSpec spec;
  };
  for (const Case& c :
       {Case{"velocity-verlet", {0.0, 2e-3, 20}}, Case{"implicit-euler-cg", {0.0, 4e-3, 4}}}) {
    std::vector<RunResult> results;
    for (int threads : {1, 2}) {
      set_kernel_threads(threads);
      if (kernel_threads() != threads) GTEST_SKIP() << "fewer than 2 processors";
      auto m = make_integrator(c.method);
      results.push_back(integrate(*cloth, *m, c.spec));
    }
    set_kernel_threads(1);
    const RunResult &one = results[0], &two = results[1];
    ASSERT_EQ(one.status, RunStatus::ok) << c.method << " " << one.message;
    ASSERT_EQ(two.status, RunStatus::ok) << c.method << " " << two.message;
    EXPECT_TRUE(one.y_final == two.y_final) << c.method;
    EXPECT_EQ(one.evals.rhs, two.evals.rhs) << c.method;
    EXPECT_EQ(one.evals.jacobian, two.evals.jacobian) << c.method;
    EXPECT_EQ(one.totals.linear_iterations, two.totals.linear_iterations) << c.method;
    EXPECT_EQ(one.totals.linear_solves, two.totals.linear_solves) << c.method;
    EXPECT_EQ(one.totals.last_residual, two.totals.last_residual) << c.method;
  }
}

}  // namespace
}  // namespace odestudy
