// The job layer's tests: the small selections they run serially and in parallel (each has
// jobs of every kind its command makes: n/a pairs, adaptive methods, a reference that other
// jobs need, region boundaries, an order fit; each runs in seconds), and mpirun.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>

#include "../processes.hpp"
#include "../report_dirs.hpp"

namespace odestudy::testing {

inline const std::string kConvergence =
    "convergence --problem exponential-decay --problem damped-spring --integrator explicit-euler "
    "--integrator rk4 --integrator velocity-verlet --integrator implicit-midpoint --integrator "
    "cvode-bdf --quick --json";
inline const std::string kStability =
    "stability --test linear --test oscillator --test decay --integrator explicit-euler "
    "--integrator rk4 --integrator verlet --integrator implicit-euler --quick --json";
inline const std::string kEnergy =
    "energy --problem damped-spring --integrator symplectic-euler --integrator rk4 --integrator "
    "implicit-midpoint --quick --json";
// Two of the collision scenes (the quick ones; each of the four rows a job).
inline const std::string kCollide = "collide --quick --scene press --scene self --json";
// A part of the quick report: a sweep cut into its pairs beside whole runs with trajectories.
inline const std::string kReport = "report --quick --part stability --no-render";

inline fs::path scratch(const std::string& tag) {
  const fs::path dir =
      fs::temp_directory_path() / ("odestudy_jobs_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Lets mpirun run as root (the tests run as root in CI and as a user elsewhere; both variables
// are ignored for a user). Under AddressSanitizer the ranks check memory errors but not leaks:
// Open MPI's plugins, unloaded in MPI_Finalize, leave allocations LeakSanitizer cannot
// attribute to a library, so no suppression can name them (a ten-line MPI program reports
// 121 KB in 3,347 allocations and exits 1). Ignored by a build without ASan.
inline const std::vector<std::string>& mpirun_environment() {
  static const std::vector<std::string> env = [] {
    const char* asan = std::getenv("ASAN_OPTIONS");
    return std::vector<std::string>{"OMPI_ALLOW_RUN_AS_ROOT=1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1",
                                    std::string("ASAN_OPTIONS=") +
                                        (asan != nullptr ? std::string(asan) + ":" : "") +
                                        "detect_leaks=0"};
  }();
  return env;
}

// mpirun -n ranks [--oversubscribe] odestudy args, with `extra` environment variables (the
// ranks on this host inherit mpirun's environment).
inline Outcome mpirun(int ranks, const std::string& args, bool oversubscribe = false,
                      const std::function<bool(pid_t)>& watch = {},
                      const std::vector<std::string>& extra = {}) {
  std::vector<std::string> argv = {ODESTUDY_MPIEXEC, "-n", std::to_string(ranks)};
  if (oversubscribe) argv.push_back("--oversubscribe");
  argv.push_back(ODESTUDY_CLI);
  for (std::string& w : words(args)) argv.push_back(std::move(w));
  std::vector<std::string> env = mpirun_environment();
  env.insert(env.end(), extra.begin(), extra.end());
  return run_process(argv, env, 240.0, watch);
}

inline int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace odestudy::testing
