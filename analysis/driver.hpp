// The fixed-step driver: t_k = t0 + k h (never t += h), one integrator step at a time, an
// observer after every step, divergence detection, and the counters of the whole run.
#pragma once

#include <chrono>
#include <functional>
#include <optional>
#include <string>

#include "odestudy/integrators/integrator.hpp"

namespace odestudy {

struct RunSpec {
  double t0 = 0.0;
  double t_end = 1.0;
  long steps = 1;  // h = (t_end - t0) / steps
  // The state counts as blown up when |y|_inf exceeds this factor times max(1, |y0|_inf).
  double blowup_factor = 1e10;

  double h() const { return (t_end - t0) / static_cast<double>(steps); }
  double time(long k) const { return t0 + static_cast<double>(k) * h(); }
};

// The step count for a requested h over [t0, t_end], or an error message when (t_end - t0)/h
// is not an integer (to a relative 1e-9), or the count is out of range.
struct StepCount {
  long steps = 0;
  std::string error;
};
StepCount steps_for(double t0, double t_end, double h, long max_steps);

enum class RunStatus { ok, diverged, failed };
std::string_view run_status_name(RunStatus s);

struct RunResult {
  RunStatus status = RunStatus::ok;
  std::string message;
  long steps_done = 0;
  std::optional<long> diverged_step;  // the step whose result was non-finite or blown up
  double diverged_t = 0.0;
  Vec y_final;
  EvalCounters evals;  // measured by the problem
  StepStats totals;    // summed over steps (message: of the failing step)
  double wall_seconds = 0.0;
};

// Called with k = 0 before the first step and after every step k = 1..steps with y(t_k).
using Observer = std::function<void(long k, double t, const Vec& y)>;

RunResult integrate(const Problem& p, Integrator& integrator, const RunSpec& spec,
                    const Observer& observe = {});

}  // namespace odestudy
