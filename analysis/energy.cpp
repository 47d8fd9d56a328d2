#include "odestudy/analysis/energy.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <stdexcept>

#include "odestudy/analysis/fit.hpp"
#include "odestudy/analysis/spectrum.hpp"
#include "odestudy/problems/constraints.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr long kSeriesPoints = 200;

// Sum of v_i^2 / (2 w_i) over the free DOFs (w the inverse masses).
double kinetic_energy(const MechanicalSystem& m, CRef v) {
  const Vec& w = m.inverse_mass();
  double e = 0.0;
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (w[i] > 0.0) e += 0.5 * v[i] * v[i] / w[i];
  return e;
}

// The problem p started from y0 instead of its own initial state; everything else is p's
// (a view: p must outlive it).
class Restarted final : public Problem, public MechanicalSystem {
 public:
  Restarted(const Problem& p, Vec y0)
      : Problem(p.parameters()), p_(p), m_(*p.mechanical()), y0_(std::move(y0)) {}

  std::string_view name() const override { return p_.name(); }
  Vec initial_state() const override { return y0_; }
  double default_t_end() const override { return p_.default_t_end(); }
  bool has_jacobian() const override { return p_.has_jacobian(); }
  std::optional<double> energy(CRef y) const override { return p_.energy(y); }
  const MechanicalSystem* mechanical() const override { return this; }

  Eigen::Index dofs() const override { return m_.dofs(); }
  const Vec& inverse_mass() const override { return m_.inverse_mass(); }
  bool velocity_dependent() const override { return m_.velocity_dependent(); }
  bool has_force_jacobians() const override { return m_.has_force_jacobians(); }
  void apply_stiffness(double t, CRef x, CRef v, Stiffness kind, CRef q, VRef out) const override {
    m_.apply_stiffness(t, x, v, kind, q, out);
  }
  const Constraints* constraints() const override { return m_.constraints(); }
  void split(CRef y, VRef x, VRef v) const override { m_.split(y, x, v); }
  void join(CRef x, CRef v, VRef y) const override { m_.join(x, v, y); }
  const Problem& owner() const override { return *this; }

 protected:
  void eval_rhs(double t, CRef y, VRef dydt) const override { p_.rhs(t, y, dydt); }
  void eval_jacobian(double t, CRef y, SpMat& J) const override { p_.jacobian(t, y, J); }
  void eval_force(double t, CRef x, CRef v, VRef f) const override { m_.force(t, x, v, f); }
  void eval_force_jacobians(double t, CRef x, CRef v, SpMat* K, SpMat* D,
                            Stiffness kind) const override {
    m_.force_jacobians(t, x, v, K, D, kind);
  }

 private:
  const Problem& p_;
  const MechanicalSystem& m_;
  Vec y0_;
};

double diameter(CRef x) {
  if (x.size() % 3 != 0) return x.maxCoeff() - x.minCoeff();
  const Eigen::Map<const Eigen::Matrix<double, 3, Eigen::Dynamic>> points(x.data(), 3,
                                                                          x.size() / 3);
  return (points.rowwise().maxCoeff() - points.rowwise().minCoeff()).norm();
}

long steps_over(double t_end, double h) {
  return std::max(1L, static_cast<long>(std::lround(t_end / h)));
}

std::string status_text(RunStatus s) {
  return std::string(run_status_name(s));
}

}  // namespace

std::string_view behaviour_name(Behaviour b) {
  switch (b) {
    case Behaviour::bounded:
      return "bounded";
    case Behaviour::growing:
      return "growing";
    case Behaviour::decaying:
      return "decaying";
  }
  return "?";
}

void Trend::add(double t, double e) {
  // Welford: running means and co-moments of (t, e).
  ++n_;
  const double dt = t - mean_t_;
  mean_t_ += dt / static_cast<double>(n_);
  mean_e_ += (e - mean_e_) / static_cast<double>(n_);
  c_tt_ += dt * (t - mean_t_);
  c_te_ += dt * (e - mean_e_);
  max_abs_ = std::max(max_abs_, std::abs(e));
  if (t <= t0_ + quarter_) first_.add(e);
  if (t >= t0_ + 3.0 * quarter_) last_.add(e);
}

Behaviour Trend::behaviour(double floor) const {
  if (first_.n == 0 || last_.n == 0) return Behaviour::bounded;
  const double shift = last_.mean() - first_.mean();
  const double spread = std::min(first_.max - first_.min, last_.max - last_.min);
  if (std::abs(shift) <= std::max(spread, floor)) return Behaviour::bounded;
  return shift > 0.0 ? Behaviour::growing : Behaviour::decaying;
}

double roundoff_floor(long steps) {
  return 10.0 * static_cast<double>(steps) * std::numeric_limits<double>::epsilon();
}

EnergyRun energy_run(const Problem& p, Integrator& integrator, const RunSpec& spec) {
  const auto e0 = p.energy(p.initial_state());
  if (!e0) throw std::invalid_argument(std::string(p.name()) + " has no energy");
  const MechanicalSystem* m = p.mechanical();
  const Eigen::Index n = m != nullptr ? m->dofs() : 0;
  Vec x(n), v(n);
  // The error is accumulated in energy units and normalized at the end, when the peak kinetic
  // energy (the scale when E0 = 0) is known; every statistic of Trend scales linearly.
  Trend trend(spec.t0, spec.t_end);
  double peak_kinetic = 0.0;
  EnergyRun out;
  // The series keeps, of every window of `stride` steps, the sample of largest |E - E0|: the
  // envelope of the error survives the thinning.
  const long stride = std::max(1L, (spec.steps + kSeriesPoints - 1) / kSeriesPoints);
  out.series.reserve(static_cast<std::size_t>(spec.steps / stride + 2));
  long window = -1;
  out.result = integrate(p, integrator, spec, [&](long k, double t, const Vec& y) {
    const double error = *p.energy(y) - *e0;
    trend.add(t, error);
    if (k / stride != window) {
      window = k / stride;
      out.series.emplace_back(t, error);
    } else if (std::abs(error) > std::abs(out.series.back().second)) {
      out.series.back() = {t, error};
    }
    if (m != nullptr && *e0 == 0.0) {
      m->split(y, x, v);
      peak_kinetic = std::max(peak_kinetic, kinetic_energy(*m, v));
    }
  });
  double scale = std::abs(*e0);
  out.normalization = "|E0|";
  if (scale == 0.0) {
    scale = peak_kinetic > 0.0 ? peak_kinetic : 1.0;
    out.normalization = peak_kinetic > 0.0 ? "peak kinetic energy (E0 = 0)" : "absolute (E0 = 0)";
  }
  for (auto& point : out.series) point.second /= scale;
  out.max_relative_error = trend.max_abs() / scale;
  out.drift_rate = trend.slope() / scale;
  // A run that blew up was growing; its statistics cover the steps before.
  out.behaviour = out.result.status == RunStatus::diverged
                      ? Behaviour::growing
                      : trend.behaviour(roundoff_floor(spec.steps) * scale);
  return out;
}

ModalDamping modal_damping(const Problem& p, const IntegratorEntry& method, double h,
                           double periods) {
  ModalDamping out;
  const FastestMode mode = fastest_mode(p);
  const MechanicalSystem& m = *p.mechanical();
  out.omega = mode.omega;
  out.omega_h = mode.omega * h;
  if (const StabilityTheory* theory = stability_theory(method.info.name);
      theory != nullptr && theory->undamped_mode)
    out.theory = mode_response(theory->undamped_mode(out.omega_h), out.omega_h);
  if (mode.omega == 0.0) {
    out.note = "no stiffness: the fastest mode does not oscillate";
    return out;
  }
  if (method.info.adaptive) {
    out.note = "adaptive: its steps vary with the tolerance, there is no fixed one-step map";
    return out;
  }
  // Displace the initial positions along the mode by 1e-5 of the system's size: small enough
  // for the linearization to hold (strains ~ 1e-5).
  const Eigen::Index n = m.dofs();
  Vec x(n), v(n);
  Vec y0 = p.initial_state();
  m.split(y0, x, v);
  const double size = std::max(diameter(x), x.lpNorm<Eigen::Infinity>());
  x += (1e-5 * (size > 0.0 ? size : 1.0) / mode.shape.lpNorm<Eigen::Infinity>()) * mode.shape;
  m.join(x, v, y0);
  const Restarted start(p, y0);

  // The modal velocity u^T M v past the start-up steps, while the mode stays linear: collection
  // stops once it exceeds ten times its peak over the first period, and a tail decayed below
  // 1e-3 of that peak (where the round-off of the positions shows) is dropped.
  const Vec weights = (mode.shape.array() / m.inverse_mass().array().max(1e-300)).matrix();
  const auto period = static_cast<long>(std::ceil(kTwoPi / out.omega_h));
  const long steps = std::max(12L, static_cast<long>(std::ceil(periods * kTwoPi / out.omega_h)));
  std::vector<Vec> modal;
  modal.reserve(static_cast<std::size_t>(steps));
  double peak = 0.0;
  bool grown = false;
  auto integrator = method.make(Parameters(method.options));
  const RunResult r =
      integrate(start, *integrator, RunSpec{0.0, static_cast<double>(steps) * h, steps},
                [&](long k, double, const Vec& y) {
                  if (k < 2 || grown) return;
                  m.split(y, x, v);
                  const double q = weights.dot(v);
                  if (k < 2 + period) {
                    peak = std::max(peak, std::abs(q));
                  } else if (std::abs(q) > 10.0 * peak) {
                    grown = true;
                    return;
                  }
                  modal.push_back(Vec::Constant(1, q));
                });
  while (!modal.empty() && std::abs(modal.back()[0]) < 1e-3 * peak) modal.pop_back();
  constexpr std::size_t kMinStates = 12;
  if (modal.size() < kMinStates) {
    out.note = r.status != RunStatus::ok ? "modal run: " + r.message
                                         : "the mode decays too fast to fit its recurrence";
    return out;
  }
  const auto fit = fit_recurrence(modal, 2, 1e-6);
  if (!fit) {
    out.note = "the modal velocity fits no recurrence of degree <= 2 (residual > 1e-6)";
    return out;
  }
  out.measured = mode_response(fit->dominant(), out.omega_h);
  return out;
}

std::optional<EnergyCase> energy_case(std::string_view problem) {
  const ProblemEntry* entry = find_problem(problem);
  if (entry == nullptr || !entry->has_energy) return std::nullopt;
  const Parameters params(entry->parameters);
  EnergyCase c;
  if (params.has("kd")) c.undamped.push_back("kd=0");
  c.modal = c.undamped;
  for (const char* name : {"g", "spin", "stretch"})
    if (params.has(name)) c.modal.push_back(std::string(name) + "=0");
  return c;
}

namespace {

constexpr double kLongPeriods = 1e4, kQuickLongPeriods = 1e2;
constexpr double kSweepPeriods = 1e2, kQuickSweepPeriods = 20;
constexpr double kModalPeriods = 20;
constexpr Eigen::Index kSmallSystem = 100;  // unknowns; larger systems run for seconds
constexpr Eigen::Index kCostlySystem = 200;

struct PlannedRun {
  double dt = 0.0;
  double t_end = 0.0;
  bool sweep = false;  // part of the step-size sweep (order fit)
};

// The runs of one problem: a sweep in omega h over a moderate time and one long run, or the
// user's step.
std::vector<PlannedRun> plan(const Problem& p, double omega, const EnergyOptions& o) {
  const bool small = p.initial_state().size() <= kSmallSystem;
  const double period = kTwoPi / omega;
  const double long_t = o.t_end ? *o.t_end
                        : small ? (o.quick ? kQuickLongPeriods : kLongPeriods) * period
                                : (o.quick ? 0.1 : 1.0) * p.default_t_end();
  const double sweep_t = o.t_end ? *o.t_end
                         : small ? (o.quick ? kQuickSweepPeriods : kSweepPeriods) * period
                                 : (o.quick ? 0.025 : 0.25) * p.default_t_end();
  std::vector<PlannedRun> runs;
  if (o.dt) {
    runs.push_back({*o.dt, long_t, false});
    return runs;
  }
  for (double omega_h : {0.2, 0.1, 0.05}) runs.push_back({omega_h / omega, sweep_t, true});
  if (long_t != sweep_t) runs.push_back({0.5 / omega, long_t, false});
  return runs;
}

// Does the method solve linear systems directly (a factorization per Newton iteration)? Two
// counted steps tell.
bool uses_direct_solves(const Problem& p, const IntegratorEntry& method) {
  auto integrator = method.make(Parameters(method.options));
  const RunResult r = integrate(p, *integrator, RunSpec{0.0, 2e-6 * p.default_t_end(), 2});
  return r.totals.linear_solves > 0 && r.totals.linear_iterations == 0;
}

EnergyOrder fit_order(const std::vector<EnergyRow>& rows, const Problem& p,
                      const IntegratorEntry& method) {
  EnergyOrder order;
  order.problem = std::string(p.name());
  order.integrator = method.info.name;
  order.expected = method.make(Parameters(method.options))->expected_order(p);
  std::vector<double> dts, errors;
  for (const EnergyRow& r : rows) {
    if (!r.max_relative_error) continue;
    if (r.behaviour != Behaviour::bounded) {
      order.note = fmt::format("not fitted: the energy error is {} at dt = {:.3g}",
                               behaviour_name(*r.behaviour), r.dt);
      return order;
    }
    if (*r.max_relative_error < 100.0 * roundoff_floor(r.steps)) continue;  // round-off
    dts.push_back(r.dt);
    errors.push_back(*r.max_relative_error);
  }
  if (dts.size() < 3) {
    order.note =
        fmt::format("not fitted: {} of the sweep's points above the round-off floor", dts.size());
    return order;
  }
  if (auto f = fit_loglog(dts, errors)) order.observed = f->slope;
  order.dts = dts;
  order.note = "slope of log max |e| vs log dt over the sweep";
  return order;
}

void constraint_rows(EnergyReport& report, const IntegratorEntry& method, const EnergyOptions& o) {
  auto cloth = make_problem("cloth");
  const double omega = fastest_mode(*cloth).omega;
  const double dt = 0.5 / omega;
  const double t_end = o.quick ? 0.1 : 0.5;
  const long steps = steps_over(t_end, dt);
  report.constraints_note = fmt::format(
      "{} on the default cloth with links=rigid, dt = 0.5 / omega_max = {:.3g} s, t_end = {:g} "
      "s; violation = max relative link error after the projection",
      method.info.name, dt, static_cast<double>(steps) * dt);
  // 0 sweeps: plain Verlet, the baseline (the links are then only the cloth's springs).
  for (long sweeps :
       o.quick ? std::vector<long>{0, 1, 4, 16} : std::vector<long>{0, 1, 2, 4, 8, 16, 32}) {
    if (o.progress) o.progress(fmt::format("constraints: {} sweeps", sweeps));
    Parameters options(method.options);
    options.set_value("iterations", static_cast<double>(sweeps));
    options.set("links", "rigid");
    auto integrator = method.make(options);
    const RunResult r =
        integrate(*cloth, *integrator, RunSpec{0.0, static_cast<double>(steps) * dt, steps});
    ConstraintRow row;
    row.iterations = sweeps;
    row.dt = dt;
    row.t_end = static_cast<double>(steps) * dt;
    row.status = status_text(r.status);
    if (r.status == RunStatus::ok) {
      row.max_violation = r.totals.constraint_violation;
      const Eigen::Index n = cloth->mechanical()->dofs();
      Vec x(n), v(n);
      cloth->mechanical()->split(r.y_final, x, v);
      row.final_violation = cloth->mechanical()->constraints()->violation(
          x, ProjectionSettings{static_cast<int>(sweeps), LinkMode::rigid, 0.1});
    }
    report.constraints.push_back(row);
  }
}

}  // namespace

EnergyReport energy_report(const std::vector<std::string>& problems,
                           const std::vector<const IntegratorEntry*>& methods, bool requested,
                           const EnergyOptions& options) {
  EnergyReport report;
  for (const std::string& name : problems) {
    const auto c = energy_case(name);
    if (!c) throw std::invalid_argument(fmt::format("problem {} has no energy", name));
    auto problem = make_problem(name, c->undamped);
    auto modal = make_problem(name, c->modal);
    const double omega = fastest_mode(*problem).omega;
    const std::vector<PlannedRun> runs = plan(*problem, omega, options);
    const Eigen::Index unknowns = problem->initial_state().size();
    for (const IntegratorEntry* method : methods) {
      EnergyRow base;
      base.problem = name;
      base.integrator = method->info.name;
      if (auto why = method->make(Parameters(method->options))->not_applicable(*problem)) {
        base.status = "n/a";
        base.reason = *why;
        report.rows.push_back(base);
        continue;
      }
      if (!requested && unknowns > kCostlySystem && uses_direct_solves(*problem, *method)) {
        base.status = "skipped";
        base.reason = fmt::format(
            "factorizes a {}-unknown system every Newton iteration; name it with --integrator "
            "to run it",
            unknowns);
        report.rows.push_back(base);
        continue;
      }
      std::map<double, ModalDamping> damping;  // by dt: the long run shares a sweep step
      std::vector<EnergyRow> sweep_rows;
      for (const PlannedRun& planned : runs) {
        EnergyRow row = base;
        row.steps = steps_over(planned.t_end, planned.dt);
        row.dt = planned.dt;
        row.t_end = static_cast<double>(row.steps) * planned.dt;
        row.omega_h = omega * planned.dt;
        if (options.progress)
          options.progress(fmt::format("energy: {} {} dt = {:.3g}, {} steps", name,
                                       method->info.name, row.dt, row.steps));
        auto integrator = method->make(Parameters(method->options));
        const EnergyRun run = energy_run(*problem, *integrator, RunSpec{0.0, row.t_end, row.steps});
        row.status = status_text(run.result.status);
        row.reason = run.result.message;
        if (run.result.status != RunStatus::failed) {
          row.series = run.series;
          row.max_relative_error = run.max_relative_error;
          row.drift_rate = run.drift_rate;
          row.behaviour = run.behaviour;
        }
        row.normalization = run.normalization;
        auto it = damping.find(planned.dt);
        if (it == damping.end())
          it =
              damping.emplace(planned.dt, modal_damping(*modal, *method, planned.dt, kModalPeriods))
                  .first;
        const ModalDamping& d = it->second;
        if (d.measured) {
          row.damping_ratio = d.measured->damping_ratio;
          row.frequency_ratio = d.measured->frequency_ratio;
        }
        if (d.theory) {
          row.damping_ratio_theory = d.theory->damping_ratio;
          row.frequency_ratio_theory = d.theory->frequency_ratio;
        }
        if (!d.note.empty()) row.reason += (row.reason.empty() ? "" : "; ") + d.note;
        if (planned.sweep) sweep_rows.push_back(row);
        report.rows.push_back(std::move(row));
      }
      // An adaptive method's error follows its tolerance, not the output step of the sweep.
      if (!options.dt && !method->info.adaptive)
        report.orders.push_back(fit_order(sweep_rows, *problem, *method));
      if (name == "cloth" && method->info.name == "verlet-constrained")
        constraint_rows(report, *method, options);
    }
  }
  if (report.constraints.empty())
    report.constraints_note = "needs the problem cloth and the integrator verlet-constrained";
  return report;
}

}  // namespace odestudy
