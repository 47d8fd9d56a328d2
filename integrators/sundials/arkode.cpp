// ARKODE ERKStep (SUNDIALS 6.4): explicit Runge-Kutta methods given by a Butcher table.
// References: Reynolds et al., "ARKODE: a flexible IVP solver infrastructure for one-step
// methods", ACM TOMS 49(2), 2023; the ARKODE User Guide v5.4.1 (SUNDIALS 6.4.1).
//
// arkode-rk4: the classical Runge-Kutta method (Kutta 1901; Hairer, Norsett and Wanner,
// Solving ODEs I, Sec. II.1), order 4, four stages,
//   k1 = f(t, y),  k2 = f(t + h/2, y + h/2 k1),  k3 = f(t + h/2, y + h/2 k2),
//   k4 = f(t + h, y + h k3),  y+ = y + h/6 (k1 + 2 k2 + 2 k3 + k4),
// built with ARKodeButcherTable_Create (c = 0, 1/2, 1/2, 1; b = 1/6, 1/3, 1/3, 1/6) and run in
// fixed-step mode, one internal step of exactly h per step() call, four f evaluations.
// Stability: R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24; real interval [-2.785, 0], imaginary
// interval |h omega| <= 2 sqrt(2) (undamped springs stay stable but are slowly damped).
//
// SUNDIALS 6.4 bug (fixed in 6.7.0): ERKStep treats every table with c_s = 1 as first-same-as-
// last and reuses the last stage f(t + h, y + h k3) as the next step's k1. For RK4 that is not
// f(t + h, y+): each step would then cost three evaluations and the method would no longer be
// RK4. We therefore restart ERKStep at (t, y) before every step (ERKStepReset: no allocation,
// counters kept), which forces k1 = f(t, y). This also makes every step start exactly at the
// caller's t = t0 + k h, with no drift of ARKODE's internal time.
//
// arkode-erk: Dormand-Prince 5(4) (Dormand and Prince, J. Comput. Appl. Math. 6, 1980), order
// 5 with an embedded order-4 error estimate, seven stages of which the last is the next step's
// first (genuinely FSAL: six evaluations per accepted step), adaptive on rtol/atol. It is the
// ode45 method; real stability interval about [-3.3, 0].
#include "odestudy/integrators/sundials/arkode.hpp"

#include <arkode/arkode_erkstep.h>
#include <fmt/format.h>

#include <array>

#include "odestudy/integrators/sundials/sundials_support.hpp"

namespace odestudy {

namespace sun = odestudy::sundials;

namespace {

// The classical RK4 tableau; A row-major, strictly lower triangular.
sun::ButcherTable classical_rk4_table() {
  constexpr int stages = 4;
  const std::array<double, stages> c = {0.0, 0.5, 0.5, 1.0};
  const std::array<double, stages* stages> A = {
      0.0, 0.0, 0.0, 0.0,  // k1 = f(t, y)
      0.5, 0.0, 0.0, 0.0,  // k2 = f(t + h/2, y + h/2 k1)
      0.0, 0.5, 0.0, 0.0,  // k3 = f(t + h/2, y + h/2 k2)
      0.0, 0.0, 1.0, 0.0,  // k4 = f(t + h, y + h k3)
  };
  const std::array<double, stages> b = {1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0};
  // Order 4, no embedding (p = 0, d = null): usable in fixed-step mode only.
  return sun::ButcherTable(
      sun::check_created(ARKodeButcherTable_Create(stages, 4, 0, const_cast<double*>(c.data()),
                                                   const_cast<double*>(A.data()),
                                                   const_cast<double*>(b.data()), nullptr),
                         "ARKodeButcherTable_Create"));
}

}  // namespace

struct ArkodeIntegrator::Impl {
  ArkodeMethod method;
  MethodInfo info;
  double rtol = 0.0;
  double atol = 0.0;
  long max_steps = 0;

  sun::RhsBinding binding;
  sun::ErrorLog log;
  sun::Continuation continuation;  // adaptive mode only: rk4 restarts at every step anyway
  double fixed_h = 0.0;            // the step size ERKStep was last told (rk4)
  // Declared in creation order, destroyed in reverse: ERKStep memory first, context last.
  sun::Context context;
  sun::Vector y;
  sun::SolverMemory<ERKStepFree> memory;

  bool fixed_step() const { return method == ArkodeMethod::rk4; }

  // A failed call: the message names the call and the flag, plus ARKODE's own explanation.
  StepStatus fail(std::string_view call, int flag, StepStats& stats) {
    stats.message = sun::flag_message(sun::Module::arkode, call, flag);
    if (!log.last_error.empty()) stats.message += ": " + log.last_error;
    continuation.invalidate();
    return StepStatus::solver_error;
  }
};

ArkodeIntegrator::ArkodeIntegrator(ArkodeMethod method, const Parameters& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.method = method;
  if (m.fixed_step()) {
    m.info = arkode_rk4_entry().info;
  } else {
    m.info = arkode_erk_entry().info;
    m.rtol = options.real("rtol");
    m.atol = options.real("atol");
    m.max_steps = options.integer("max_steps");
  }
}

ArkodeIntegrator::~ArkodeIntegrator() = default;

const MethodInfo& ArkodeIntegrator::info() const {
  return impl_->info;
}

void ArkodeIntegrator::init(const Problem& p, double t0, const Vec& y0) {
  Impl& m = *impl_;
  m.memory.reset();
  m.y.reset();
  if (!m.context) m.context = sun::make_context();
  m.binding.problem = &p;
  // A fixed-step method cannot retry a step, so a non-finite f is left to show in the state.
  m.binding.flag_nonfinite = !m.fixed_step();
  m.fixed_h = 0.0;

  m.y = sun::make_vector(y0.size(), m.context.get());
  sun::view(m.y.get()) = y0;
  m.memory.reset(sun::check_created(
      ERKStepCreate(sun::rhs_callback, t0, m.y.get(), m.context.get()), "ERKStepCreate"));
  void* mem = m.memory.get();
  using sun::check_flag, sun::Module;
  check_flag(Module::arkode, "ERKStepSetUserData", ERKStepSetUserData(mem, &m.binding));
  check_flag(Module::arkode, "ERKStepSetErrHandlerFn",
             ERKStepSetErrHandlerFn(mem, sun::ErrorLog::handler, &m.log));
  if (m.fixed_step()) {
    const sun::ButcherTable table = classical_rk4_table();  // ERKStep keeps a copy
    check_flag(Module::arkode, "ERKStepSetTable", ERKStepSetTable(mem, table.get()));
  } else {
    check_flag(Module::arkode, "ERKStepSetTableNum",
               ERKStepSetTableNum(mem, ARKODE_DORMAND_PRINCE_7_4_5));
    check_flag(Module::arkode, "ERKStepSStolerances", ERKStepSStolerances(mem, m.rtol, m.atol));
    check_flag(Module::arkode, "ERKStepSetMaxNumSteps", ERKStepSetMaxNumSteps(mem, m.max_steps));
  }
  m.continuation.resize(y0.size());
  m.continuation.record(t0, 0.0, y0);
}

StepStatus ArkodeIntegrator::step(const Problem& p, double t, double h, Vec& y, StepStats& stats) {
  Impl& m = *impl_;
  if (!m.memory) {
    stats.message = "arkode: step() before init()";
    return StepStatus::solver_error;
  }
  if (h == 0.0) return StepStatus::ok;
  m.binding.problem = &p;
  void* mem = m.memory.get();
  N_Vector yv = m.y.get();
  m.log.last_error.clear();
  int flag = 0;
  double t_reached = t;
  if (m.fixed_step()) {
    // Restart at (t, y) so that k1 = f(t, y) (see the header comment), then one step of h.
    sun::view(yv) = y;
    if ((flag = ERKStepReset(mem, t, yv)) < 0) return m.fail("ERKStepReset", flag, stats);
    if (h != m.fixed_h) {
      if ((flag = ERKStepSetFixedStep(mem, h)) < 0)
        return m.fail("ERKStepSetFixedStep", flag, stats);
      m.fixed_h = h;
    }
    flag = ERKStepEvolve(mem, t + h, yv, &t_reached, ARK_ONE_STEP);
  } else {
    if (!m.continuation.continues(t, h, y)) {
      sun::view(yv) = y;
      if ((flag = ERKStepReset(mem, t, yv)) < 0) return m.fail("ERKStepReset", flag, stats);
    }
    flag = ERKStepEvolve(mem, t + h, yv, &t_reached, ARK_NORMAL);
  }
  if (flag < 0) return m.fail("ERKStepEvolve", flag, stats);
  y = sun::view(yv);
  if (!y.allFinite()) {
    stats.message = fmt::format("arkode: non-finite state at t = {}", t + h);
    m.continuation.invalidate();
    return StepStatus::diverged;
  }
  m.continuation.record(t + h, h, y);
  return StepStatus::ok;
}

ArkodeCounters ArkodeIntegrator::solver_counters() const {
  ArkodeCounters c;
  if (void* mem = impl_->memory.get()) {
    // The getters fail only on a null memory; a counter they cannot read stays 0.
    (void)ERKStepGetNumSteps(mem, &c.steps);
    (void)ERKStepGetNumStepAttempts(mem, &c.step_attempts);
    (void)ERKStepGetNumRhsEvals(mem, &c.rhs_evals);
    (void)ERKStepGetNumErrTestFails(mem, &c.error_test_failures);
  }
  return c;
}

const IntegratorEntry& arkode_rk4_entry() {
  static const IntegratorEntry entry{
      MethodInfo{"arkode-rk4", 4, Family::peer, false,
                 "SUNDIALS ARKODE ERKStep, classical RK4 in fixed-step mode"},
      {},
      [](const Parameters& options) -> std::unique_ptr<Integrator> {
        return std::make_unique<ArkodeIntegrator>(ArkodeMethod::rk4, options);
      }};
  return entry;
}

const IntegratorEntry& arkode_erk_entry() {
  static const IntegratorEntry entry{
      MethodInfo{"arkode-erk", 5, Family::peer, true,
                 "SUNDIALS ARKODE ERKStep, adaptive Dormand-Prince 5(4)"},
      {
          ParameterSpec::positive("rtol", 1e-6, "relative tolerance"),
          ParameterSpec::positive("atol", 1e-6,
                                  "absolute tolerance; equal to rtol, the error weights "
                                  "1/(rtol |y_i| + atol) are those of the mixed-max norm"),
          ParameterSpec::integer("max_steps", 100000, 1, 1000000000000L,
                                 "internal steps allowed per step() call (per output interval)"),
      },
      [](const Parameters& options) -> std::unique_ptr<Integrator> {
        return std::make_unique<ArkodeIntegrator>(ArkodeMethod::dormand_prince, options);
      }};
  return entry;
}

}  // namespace odestudy
