// The linear solvers of the linearized implicit methods (baraff-witkin, implicit-euler-cg) at a
// frame-rate step, h = 1/60 s, on the default cloth
// (pinned at two corners, falling from rest) at n = 32 ... 256: each benchmark iteration is the
// first kSteps steps of the fall (init() and its symbolic analysis outside the timing), so that
// factor-pcg's cycle of refactorizations is in every measurement. Solvers: jacobi (today's CG),
// ic (IC(0) CG), cholmod (the refactor-every-step baseline), factor-pcg (CG preconditioned by
// an earlier step's factor), mg (CG preconditioned by a geometric multigrid V-cycle), auto
// (the default: ic or mg by size, kAutoIcDofs).
//
// Counters: ms a step, steps and simulated seconds per wall second, CG iterations,
// factorizations and fallbacks a step, and the bytes a particle of the solver's storage
// (linearized_implicit_bytes) and of CHOLMOD's factor (its symbolic analysis). After the run
// the program prints, from the same run, each solver's time a step over the cholmod baseline's
// at every n, and the cost exponent p of time a step ~ particles^p fitted (least squares in
// log-log) over the sizes that ran. The BLAS the process resolved is in the context.
//
// jacobi runs up to n = 64 and ic up to n = 128: beyond, one step takes seconds to minutes
// (issue 15's measurements). implicit-euler-cg runs with cholmod: whether it fails a step at
// h = 1/60 is the question there; its matrix M - h^2 K differs from baraff-witkin's by the
// damping term only, so the solvers compare alike.
//
// Names: fall/METHOD/SOLVER/n:N.
#include <fmt/format.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "bench/bench_support.hpp"
#include "odestudy/integrators/linearized_implicit.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/sparse_cholesky.hpp"

namespace odestudy::bench {

namespace {

constexpr double kFrame = 1.0 / 60.0;
constexpr long kSteps = 20;  // a third of a second of the fall
constexpr int kSolverSizes[] = {32, 64, 128, 256};
struct MethodSolvers {
  const char* method;
  std::vector<const char*> solvers;
};
const MethodSolvers kMethods[] = {
    {"baraff-witkin", {"jacobi", "ic", "cholmod", "factor-pcg", "mg", "auto"}},
    {"implicit-euler-cg", {"cholmod"}},
};

int largest_size(const std::string& solver) {
  if (solver == "jacobi") return 64;
  if (solver == "ic") return 128;
  return 256;
}

// Seconds a step, by "method/solver" and n, for the summary.
std::map<std::string, std::map<int, double>>& seconds_per_step() {
  static std::map<std::string, std::map<int, double>> table;
  return table;
}

void fall(benchmark::State& state, const std::string& method, const std::string& solver, int n) {
  const auto cloth = make_cloth(n);
  const IntegratorEntry& entry = *find_integrator(method);
  Parameters options(entry.options);
  options.set("solver", solver);
  const auto integrator = entry.make(options);
  const Vec y0 = cloth->initial_state();
  Vec y = y0;
  StepStats stats;
  double seconds = 0.0;
  long steps = 0;
  for (auto _ : state) {
    state.PauseTiming();
    y = y0;
    integrator->init(*cloth, 0.0, y);
    Stopwatch w;
    state.ResumeTiming();
    w.start();
    for (long k = 0; k < kSteps; ++k) {
      if (integrator->step(*cloth, static_cast<double>(k) * kFrame, kFrame, y, stats) !=
          StepStatus::ok) {
        state.SkipWithError(stats.message.c_str());
        return;
      }
    }
    seconds += w.seconds();
    steps += kSteps;
  }
  const double per_step = seconds / static_cast<double>(steps);
  seconds_per_step()[method + "/" + solver][n] = per_step;
  const auto per = [&](long total) {
    return static_cast<double>(total) / static_cast<double>(steps);
  };
  const double particles = static_cast<double>(n) * n;
  state.SetItemsProcessed(steps);
  state.counters["n"] = n;
  state.counters["ms_per_step"] = 1e3 * per_step;
  state.counters["steps_per_wall_s"] = 1.0 / per_step;
  state.counters["sim_s_per_wall_s"] = kFrame / per_step;
  state.counters["cg_iters_per_step"] = per(stats.linear_iterations);
  state.counters["factorizations_per_step"] = per(stats.factorizations);
  state.counters["fallbacks"] = static_cast<double>(stats.solver_fallbacks);
  const NetworkSize size = find_problem("cloth")->size(cloth->parameters());
  state.counters["solver_bytes_per_particle"] =
      linearized_implicit_bytes(size, linear_solve_options(options)) / particles;
  // The factor as CHOLMOD's symbolic analysis sizes it, on the pattern of A (that of K).
  SparseCholesky cholesky;
  Vec x(cloth->dofs()), v(cloth->dofs());
  cloth->split(y0, x, v);
  SpMat K;
  cloth->force_jacobians(0.0, x, v, &K, nullptr, Stiffness::spring_definite);
  cholesky.analyze(K);
  state.counters["factor_bytes_per_particle"] = cholesky.factor_bytes() / particles;
}

void register_all() {
  for (const MethodSolvers& m : kMethods) {
    for (const char* solver : m.solvers) {
      for (int n : kSolverSizes) {
        if (n > largest_size(solver)) continue;
        const std::string method = m.method;
        benchmark::RegisterBenchmark(
            fmt::format("fall/{}/{}/n:{}", method, solver, n).c_str(),
            [method, solver, n](benchmark::State& s) { fall(s, method, solver, n); })
            ->UseRealTime()
            ->Unit(benchmark::kMillisecond)
            ->Iterations(n <= 32 ? 3 : 1);
      }
    }
  }
}

// The ratios to the cholmod baseline and the cost exponents, from this run.
void print_summary() {
  const auto& table = seconds_per_step();
  if (table.empty()) return;
  fmt::print("\nAt h = 1/60 on the default cloth, {} steps of the fall; BLAS: {}\n", kSteps,
             blas_description());
  fmt::print("{:<30}{:>6}{:>12}{:>14}{:>12}\n", "method/solver", "n", "ms/step", "/ cholmod",
             "steps/s");
  for (const auto& [name, by_n] : table) {
    // The baseline: the same method refactorizing with CHOLMOD every step.
    const auto baseline = table.find(name.substr(0, name.find('/')) + "/cholmod");
    for (const auto& [n, s] : by_n) {
      std::string ratio = "-";
      if (baseline != table.end() && baseline->second.count(n))
        ratio = fmt::format("{:.3f}", s / baseline->second.at(n));
      fmt::print("{:<30}{:>6}{:>12.3f}{:>14}{:>12.1f}\n", name, n, 1e3 * s, ratio, 1.0 / s);
    }
  }
  fmt::print("\ncost exponent p of time/step ~ particles^p (least squares, log-log)\n");
  for (const auto& [name, by_n] : table) {
    if (by_n.size() < 2) continue;
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double m = static_cast<double>(by_n.size());
    for (const auto& [n, s] : by_n) {
      const double lx = std::log(static_cast<double>(n) * n), ly = std::log(s);
      sx += lx;
      sy += ly;
      sxx += lx * lx;
      sxy += lx * ly;
    }
    const double p = (m * sxy - sx * sy) / (m * sxx - sx * sx);
    fmt::print("{:<30} p = {:.3f} over n = {} ... {}\n", name, p, by_n.begin()->first,
               by_n.rbegin()->first);
  }
}

}  // namespace

}  // namespace odestudy::bench

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::AddCustomContext("blas", odestudy::blas_description());
  odestudy::bench::register_all();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  odestudy::bench::print_summary();
  return 0;
}
