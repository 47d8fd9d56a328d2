#include "odestudy/analysis/driver.hpp"

#include <fmt/format.h>

#include <cmath>

namespace odestudy {

std::string_view run_status_name(RunStatus s) {
  switch (s) {
    case RunStatus::ok:
      return "ok";
    case RunStatus::diverged:
      return "diverged";
    case RunStatus::failed:
      return "failed";
  }
  return "?";
}

StepCount steps_for(double t0, double t_end, double h, long max_steps) {
  const double ratio = (t_end - t0) / h;
  if (!std::isfinite(ratio) || ratio < 0.5)
    return {0, fmt::format("(t_end - t0)/h = {:g} is not a positive number of steps", ratio)};
  if (ratio > static_cast<double>(max_steps))
    return {0,
            fmt::format("(t_end - t0)/h = {:g} steps exceeds the limit of {}", ratio, max_steps)};
  const double n = std::round(ratio);
  if (std::abs(ratio - n) > 1e-9 * n)
    return {0, fmt::format("(t_end - t0)/h = {:.12g} is not an integer; choose h = T/N or "
                           "give --steps",
                           ratio)};
  return {static_cast<long>(n), {}};
}

RunResult integrate(const Problem& p, Integrator& integrator, const RunSpec& spec,
                    const Observer& observe) {
  RunResult r;
  Vec y = p.initial_state();
  const double h = spec.h();
  const double bound = spec.blowup_factor * std::max(1.0, y.lpNorm<Eigen::Infinity>());
  const EvalCounters before = p.counters();
  const auto start = std::chrono::steady_clock::now();

  integrator.init(p, spec.t0, y);
  if (observe) observe(0, spec.t0, y);
  for (long k = 0; k < spec.steps; ++k) {
    const double t = spec.time(k);
    StepStats s;
    const StepStatus status = integrator.step(p, t, h, y, s);
    r.totals.newton_iterations += s.newton_iterations;
    r.totals.linear_iterations += s.linear_iterations;
    r.totals.linear_solves += s.linear_solves;
    r.totals.constraint_iterations += s.constraint_iterations;
    r.totals.constraint_violation = std::max(r.totals.constraint_violation, s.constraint_violation);
    r.totals.last_residual = s.last_residual;
    if (status != StepStatus::ok) {
      r.status = status == StepStatus::diverged ? RunStatus::diverged : RunStatus::failed;
      r.message =
          fmt::format("step {} at t = {:g}: {}: {}", k + 1, t, status_name(status), s.message);
      if (r.status == RunStatus::diverged) {
        r.diverged_step = k + 1;
        r.diverged_t = spec.time(k + 1);
      }
      break;
    }
    r.steps_done = k + 1;
    const bool finite = y.allFinite();
    const double size = finite ? y.lpNorm<Eigen::Infinity>() : 0.0;
    if (!finite || size > bound) {
      r.status = RunStatus::diverged;
      r.diverged_step = k + 1;
      r.diverged_t = spec.time(k + 1);
      r.message =
          finite
              ? fmt::format("state blew up at step {} (t = {:g}): |y|_inf = {:.3e} > {:.1e}", k + 1,
                            r.diverged_t, size, bound)
              : fmt::format("state became non-finite at step {} (t = {:g})", k + 1, r.diverged_t);
      break;
    }
    if (observe) observe(k + 1, spec.time(k + 1), y);
  }
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.evals.rhs = p.counters().rhs - before.rhs;
  r.evals.jacobian = p.counters().jacobian - before.jacobian;
  r.y_final = std::move(y);
  return r;
}

}  // namespace odestudy
