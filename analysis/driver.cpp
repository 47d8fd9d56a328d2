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
  SteppedRun run(p, integrator, spec.t0, spec.h(), p.initial_state(), spec.blowup_factor);
  if (observe) observe(0, spec.t0, run.y());
  run.advance(spec.steps, observe);
  return run.finish();
}

SteppedRun::SteppedRun(const Problem& p, Integrator& integrator, double t0, double h, Vec y0,
                       double blowup_factor, long first_step)
    : p_(p),
      integrator_(integrator),
      t0_(t0),
      h_(h),
      bound_(blowup_factor * std::max(1.0, y0.lpNorm<Eigen::Infinity>())),
      first_step_(first_step),
      y_(std::move(y0)),
      before_(p.counters()),
      before_work_(p.work_counters()),
      start_(std::chrono::steady_clock::now()) {
  integrator_.init(p_, t0_, y_);
}

long SteppedRun::advance(long steps, const Observer& observe) {
  RunResult& r = result_;
  const long done_before = r.steps_done;
  for (long i = 0; i < steps && !stopped(); ++i) {
    const long k = step();
    const double t = time(k);
    StepStats s;
    const StepStatus status = integrator_.step(p_, t, h_, y_, s);
    r.totals.newton_iterations += s.newton_iterations;
    r.totals.line_search_backtracks += s.line_search_backtracks;
    r.totals.linear_iterations += s.linear_iterations;
    r.totals.linear_solves += s.linear_solves;
    r.totals.factorizations += s.factorizations;
    r.totals.solver_fallbacks += s.solver_fallbacks;
    r.totals.constraint_iterations += s.constraint_iterations;
    r.totals.constraint_violation = std::max(r.totals.constraint_violation, s.constraint_violation);
    r.totals.last_residual = s.last_residual;
    if (status != StepStatus::ok) {
      r.status = status == StepStatus::diverged ? RunStatus::diverged : RunStatus::failed;
      r.message =
          fmt::format("step {} at t = {:g}: {}: {}", k + 1, t, status_name(status), s.message);
      if (r.status == RunStatus::diverged) {
        r.diverged_step = k + 1;
        r.diverged_t = time(k + 1);
      }
      break;
    }
    r.steps_done += 1;
    const bool finite = y_.allFinite();
    const double size = finite ? y_.lpNorm<Eigen::Infinity>() : 0.0;
    if (!finite || size > bound_) {
      r.status = RunStatus::diverged;
      r.diverged_step = k + 1;
      r.diverged_t = time(k + 1);
      r.message =
          finite
              ? fmt::format("state blew up at step {} (t = {:g}): |y|_inf = {:.3e} > {:.1e}", k + 1,
                            r.diverged_t, size, bound_)
              : fmt::format("state became non-finite at step {} (t = {:g})", k + 1, r.diverged_t);
      break;
    }
    if (observe) observe(k + 1, time(k + 1), y_);
  }
  return r.steps_done - done_before;
}

RunResult SteppedRun::finish() {
  RunResult r = result_;
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  r.evals.rhs = p_.counters().rhs - before_.rhs;
  r.evals.jacobian = p_.counters().jacobian - before_.jacobian;
  r.work = p_.work_counters();
  for (std::size_t k = 0; k < r.work.size() && k < before_work_.size(); ++k)
    r.work[k].value -= before_work_[k].value;
  r.y_final = y_;
  return r;
}

}  // namespace odestudy
