// One step of every registered integrator on the default cloth at n = 16 .. 256, with the
// peers (arkode-rk4, odeint-rk4, CVODE BDF) on the same right-hand side, so that ratios such as
// rk4 / arkode-rk4 come from one run. Counters: steps/s (items), force evaluations, linear
// iterations and (adaptive methods) internal steps per step() call.
//
// Step size h(n) = min(RK4's imaginary limit 2 sqrt 2 / omega_max / 4, explicit Euler's damping
// limit 2 / rate_max / 2), with omega_max = 2.07e3 n / 10 rad/s and rate_max = 959 (n / 10)^2 /s
// scaled from the n = 10 values in cloth.hpp (omega ~ 1 / sqrt(m) ~ n, rate ~ 1 / m ~ n^2),
// so that every explicit method is stable and the state stays physical. Fixed-step methods
// restart from the initial state every kRestart steps (outside the timing). Adaptive methods
// are called with the same h in CVODE's / ARKODE's normal mode, continuing; the time per
// internal step is reported beside the time per call.
#include <algorithm>
#include <cmath>

#include "bench/bench_support.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/sundials/arkode.hpp"
#include "odestudy/integrators/sundials/cvode.hpp"

namespace odestudy::bench {

namespace {

constexpr long kRestart = 1000;

double step_size(int n) {
  const double scale = static_cast<double>(n) / 10.0;
  const double rk4 = 0.25 * 2.0 * std::sqrt(2.0) / (2.07e3 * scale);
  const double euler = 0.5 * 2.0 / (959.0 * scale * scale);
  return std::min(rk4, euler);
}

// The largest n each method is run at, where one step takes too long beyond (a sparse LU of
// the 3 n^2 or 6 n^2 unknowns); the report states the skips.
int largest_size(const std::string& method) {
  if (method == "implicit-euler" || method == "implicit-midpoint") return 32;
  if (method == "cvode-bdf-spgmr") return 128;
  if (method.starts_with("cvode")) return 64;
  return 256;
}

struct Variant {
  std::string label;  // benchmark name
  std::string method;
  std::vector<std::string> options;
};

void one_step(benchmark::State& state, const Variant& variant, int n) {
  set_threads(1);  // the peers are serial
  const auto cloth = make_cloth(n);
  const IntegratorEntry& entry = *find_integrator(variant.method);
  Parameters options(entry.options);
  for (const std::string& o : variant.options) {
    const auto [name, value] = split_assignment(o);
    options.set(name, value);
  }
  const auto integrator = entry.make(options);
  if (auto why = integrator->not_applicable(*cloth)) {
    state.SkipWithError(why->c_str());
    return;
  }
  const bool adaptive = entry.info.adaptive;
  const double h = step_size(n);
  const Vec y0 = cloth->initial_state();
  Vec y = y0;
  integrator->init(*cloth, 0.0, y);
  cloth->reset_counters();
  StepStats stats;
  long k = 0;
  long calls = 0;
  const long steps_before = adaptive_internal_steps(*integrator);
  Stopwatch w;
  w.start();
  for (auto _ : state) {
    if (integrator->step(*cloth, static_cast<double>(k) * h, h, y, stats) != StepStatus::ok) {
      state.SkipWithError(stats.message.c_str());
      return;
    }
    ++k;
    ++calls;
    if (!adaptive && k == kRestart) {
      state.PauseTiming();
      y = y0;
      k = 0;
      integrator->init(*cloth, 0.0, y);
      state.ResumeTiming();
    }
  }
  const double seconds = w.seconds();
  const auto per_call = [&](double total) { return total / static_cast<double>(calls); };
  state.SetItemsProcessed(calls);
  state.counters["n"] = n;
  state.counters["h"] = h;
  state.counters["springs"] = static_cast<double>(cloth->springs().size());
  state.counters["force_evals_per_step"] = per_call(static_cast<double>(cloth->counters().rhs));
  state.counters["jacobians_per_step"] = per_call(static_cast<double>(cloth->counters().jacobian));
  state.counters["linear_iters_per_step"] = per_call(static_cast<double>(stats.linear_iterations));
  if (adaptive) {
    const double internal =
        static_cast<double>(adaptive_internal_steps(*integrator) - steps_before);
    state.counters["internal_steps_per_call"] = per_call(internal);
    if (internal > 0) state.counters["us_per_internal_step"] = 1e6 * seconds / internal;
  }
}

// rk4's step() against the four force evaluations it makes (Problem::rhs on the same state
// into four buffers), timed alternately on one thread: the ratio is the cost of the stage
// vectors (y + h/2 k, the final combination) over the forces. Target <= 1.1.
void rk4_overhead(benchmark::State& state, int n) {
  set_threads(1);
  const auto cloth = make_cloth(n);
  const auto integrator = find_integrator("rk4")->make(Parameters(find_integrator("rk4")->options));
  const double h = step_size(n);
  const Vec y0 = cloth->initial_state();
  Vec y = y0;
  integrator->init(*cloth, 0.0, y);
  std::vector<Vec> k(4, Vec(y0.size()));
  StepStats stats;
  long steps = 0;
  const Medians m = alternate(
      state,
      [&] {
        // Restarted every kRestart steps, as in one_step (a copy, the same for both sides'
        // caches: y0 is not touched by the forces).
        if (++steps % kRestart == 0) y = y0;
        integrator->step(*cloth, 0.0, h, y, stats);
      },
      [&] {
        for (Vec& ki : k) cloth->rhs(0.0, y, ki);
      });
  state.counters["n"] = n;
  state.counters["step_us"] = 1e6 * m.a;
  state.counters["four_forces_us"] = 1e6 * m.b;
  state.counters["step_over_four_forces"] = m.a / m.b;
}

std::vector<Variant> variants() {
  std::vector<Variant> list;
  for (const IntegratorEntry& e : integrator_registry())
    list.push_back({e.info.name, e.info.name, {}});
  // CVODE BDF with its iterative solver beside the default (KLU above 200 unknowns).
  list.push_back({"cvode-bdf-spgmr", "cvode-bdf", {"linear_solver=spgmr"}});
  return list;
}

void register_all() {
  for (const Variant& v : variants()) {
    for (int n : kSizes) {
      if (n > largest_size(v.label)) continue;
      benchmark::RegisterBenchmark(("step/" + v.label + "/n:" + std::to_string(n)).c_str(),
                                   [v, n](benchmark::State& s) { one_step(s, v, n); })
          ->UseRealTime()
          ->Unit(benchmark::kMicrosecond);
    }
  }
  for (int n : kSizes)
    benchmark::RegisterBenchmark(("rk4_overhead/n:" + std::to_string(n)).c_str(),
                                 [n](benchmark::State& s) { rk4_overhead(s, n); })
        ->UseRealTime()
        ->Unit(benchmark::kMicrosecond);
}

}  // namespace

}  // namespace odestudy::bench

int main(int argc, char** argv) {
  odestudy::bench::register_all();
  return odestudy::bench::run_benchmarks(argc, argv);
}
