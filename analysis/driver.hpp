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
  // The change of the problem's work counters over the run (Problem::work_counters()).
  std::vector<WorkCounter> work;
  StepStats totals;  // summed over steps (message: of the failing step)
  double wall_seconds = 0.0;
};

// Called with k = 0 before the first step and after every step k = 1..steps with y(t_k).
using Observer = std::function<void(long k, double t, const Vec& y)>;

RunResult integrate(const Problem& p, Integrator& integrator, const RunSpec& spec,
                    const Observer& observe = {});

// A fixed-step run advanced piece by piece: integrate() is one such run taken to its end; the
// interactive server (app/serve) advances one a frame at a time and starts a new one from the
// current state when h or the integrator changes. Step k (numbered from first_step + 1) ends
// at t_k = t0 + (k - first_step) h; the divergence test and the messages are integrate()'s.
class SteppedRun {
 public:
  // Calls integrator.init(p, t0, y0); the blow-up bound is blowup_factor * max(1, |y0|_inf).
  SteppedRun(const Problem& p, Integrator& integrator, double t0, double h, Vec y0,
             double blowup_factor = RunSpec{}.blowup_factor, long first_step = 0);

  // Takes up to `steps` steps, fewer when one fails or diverges (the run then stays stopped);
  // observe(k, t_k, y) after each completed one. Returns the number of steps taken.
  long advance(long steps, const Observer& observe = {});

  bool stopped() const { return result_.status != RunStatus::ok; }
  long step() const { return first_step_ + result_.steps_done; }  // the last completed step
  double time(long k) const { return t0_ + static_cast<double>(k - first_step_) * h_; }
  double t() const { return time(step()); }
  double h() const { return h_; }
  // The state after the last completed step; after a failed step, what the integrator left
  // (integrate() reports it as y_final); after a divergence, the diverged state.
  const Vec& y() const { return y_; }
  // Status, message, steps_done and the summed step statistics so far.
  const RunResult& progress() const { return result_; }
  // The result with y_final, the measured evaluations and the wall time since construction.
  RunResult finish();

 private:
  const Problem& p_;
  Integrator& integrator_;
  double t0_, h_, bound_;
  long first_step_;
  Vec y_;
  EvalCounters before_;
  std::vector<WorkCounter> before_work_;
  std::chrono::steady_clock::time_point start_;
  RunResult result_;
};

}  // namespace odestudy
