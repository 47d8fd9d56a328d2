#include "odestudy/analysis/convergence.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "odestudy/analysis/fit.hpp"
#include "odestudy/analysis/norms.hpp"

namespace odestudy {

namespace {

// The step of N steps over [0, T], and the time of a local-error point.
double step_of(double t_end, long steps) {
  return t_end / static_cast<double>(steps);
}

}  // namespace

AuditReference audit_reference(const Problem& p, const ConvergenceOptions& o) {
  AuditReference a;
  a.t_end = o.t_end > 0.0 ? o.t_end : p.default_t_end();
  if (o.local) {
    // t = h for every step size of the sweep, in increasing order (finest first).
    for (int j = o.max_refinements - 1; j >= 0; --j) a.times.push_back(step_of(a.t_end, o.n0 << j));
  } else {
    for (int j = 1; j <= o.samples; ++j)
      a.times.push_back(a.t_end * static_cast<double>(j) / static_cast<double>(o.samples));
  }
  a.ref = make_reference(p, 0.0, a.times);
  return a;
}

namespace {

// One step of h = T/steps from the initial state, against the reference at t = h.
ConvergencePoint measure_local(const Problem& p, Integrator& integrator, const AuditReference& a,
                               long steps) {
  ConvergencePoint pt;
  pt.steps = steps;
  pt.dt = step_of(a.t_end, steps);
  const auto at = std::find(a.times.begin(), a.times.end(), pt.dt);
  const Vec& reference = a.ref.states[static_cast<std::size_t>(at - a.times.begin())];
  RunResult r = integrate(p, integrator, RunSpec{0.0, pt.dt, 1}, [&](long k, double, const Vec& y) {
    if (k == 1) pt.error_max = pt.error_final = mixed_error(y, reference);
  });
  pt.status = r.status;
  pt.rhs_evals = r.evals.rhs;
  if (r.status != RunStatus::ok) pt.note = r.message;
  return pt;
}

// One run, with its errors measured at the sample times.
ConvergencePoint measure(const Problem& p, Integrator& integrator, const AuditReference& a,
                         long steps, int samples) {
  ConvergencePoint pt;
  pt.steps = steps;
  RunSpec spec{0.0, a.t_end, steps};
  pt.dt = spec.h();
  const long stride = steps / samples;
  RunResult r = integrate(p, integrator, spec, [&](long k, double, const Vec& y) {
    if (k == 0 || k % stride != 0) return;
    const auto j = static_cast<std::size_t>(k / stride - 1);
    const double e = mixed_error(y, a.ref.states[j]);
    pt.error_max = std::max(pt.error_max, e);
    if (k == steps) pt.error_final = e;
  });
  pt.status = r.status;
  pt.rhs_evals = r.evals.rhs;
  if (r.status != RunStatus::ok) pt.note = r.message;
  return pt;
}

// The asymptotic range of one error measure: the points above the accuracy floor and, for
// step sweeps, below max_error. Returns the fitted slope, or nullopt with fewer than 3 points.
std::optional<double> fit_measure(ConvergenceRow& row, const ConvergenceOptions& o,
                                  bool against_rtol, double ConvergencePoint::*error,
                                  bool ConvergencePoint::*used, bool write_notes) {
  std::vector<double> x, e;
  for (auto& pt : row.points) {
    if (pt.status != RunStatus::ok) continue;  // its note says why
    const long steps_run = o.local ? 1 : std::max<long>(pt.steps, 1);
    const double roundoff = static_cast<double>(steps_run) * std::numeric_limits<double>::epsilon();
    const double floor = std::max(row.reference_floor, roundoff);
    std::string note;
    if (!against_rtol && pt.*error > o.max_error) {
      note = fmt::format("pre-asymptotic: error {:.2e} > {:.0e}", pt.*error, o.max_error);
    } else if (pt.*error < o.floor_factor * floor) {
      note = fmt::format("at the accuracy floor: error {:.2e} < {:g} x floor {:.1e}", pt.*error,
                         o.floor_factor, floor);
    } else {
      pt.*used = true;
      x.push_back(against_rtol ? pt.rtol : pt.dt);
      e.push_back(pt.*error);
    }
    if (write_notes && !note.empty()) pt.note = note;
  }
  if (x.size() < 3) return std::nullopt;
  auto f = fit_loglog(x, e);
  return f ? std::optional<double>(f->slope) : std::nullopt;
}

// Fits both measures. The verdict rests on the maximum over the sample times (the order of
// the global error uniformly on [0, T]); the final-time order alone can superconverge at a
// special T (symplectic Euler is conjugate to Verlet, so on the oscillator its O(h) error
// cancels after whole periods), which the row then points out.
void fit(ConvergenceRow& row, const ConvergenceOptions& o, bool against_rtol) {
  row.observed_order_max = fit_measure(row, o, against_rtol, &ConvergencePoint::error_max,
                                       &ConvergencePoint::used, true);
  row.observed_order = fit_measure(row, o, against_rtol, &ConvergencePoint::error_final,
                                   &ConvergencePoint::used_final, false);
  if (!row.observed_order_max) {
    row.verdict = "inconclusive";
    row.reason = "fewer than 3 points in the asymptotic range";
    return;
  }
  if (against_rtol) {
    row.verdict = "info";
    return;
  }
  const double expected = *row.expected_order;
  const double observed = *row.observed_order_max;
  if (std::abs(observed - expected) <= o.tolerance) {
    row.verdict = "agrees";
    if (row.observed_order && std::abs(*row.observed_order - expected) > o.tolerance) {
      row.reason = fmt::format(
          "the error at T alone has order {:.2f}: T is a special time for this pair "
          "(the order of the max over samples decides)",
          *row.observed_order);
    }
    return;
  }
  // Local slopes between consecutive fitted points, coarse to fine. A range that is still
  // pre-asymptotic shows them falling toward the expected order from above; a defect (a wrong
  // coefficient) lowers the order instead, so only a too-high, converging slope qualifies.
  std::vector<double> local;
  const ConvergencePoint* prev = nullptr;
  for (const auto& pt : row.points) {
    if (!pt.used) continue;
    if (prev != nullptr)
      local.push_back(std::log(prev->error_max / pt.error_max) / std::log(prev->dt / pt.dt));
    prev = &pt;
  }
  bool falling = local.size() >= 2;
  for (std::size_t i = 1; i < local.size(); ++i) falling = falling && local[i] < local[i - 1];
  std::string slopes;
  for (double l : local) slopes += fmt::format("{}{:.2f}", slopes.empty() ? "" : ", ", l);
  if (falling && observed > expected && local.back() - expected < observed - expected) {
    row.verdict = "pre-asymptotic";
    row.reason = fmt::format(
        "local slopes {} fall toward {} as h shrinks, but the accuracy floor is reached before "
        "the asymptotic range",
        slopes, *row.expected_order);
  } else {
    row.verdict = "disagrees";
    row.reason = fmt::format("local slopes {}", slopes);
  }
}

}  // namespace

ConvergenceRow audit_convergence(const Problem& p, const IntegratorEntry& method,
                                 const AuditReference& a, const ConvergenceOptions& o) {
  return audit_convergence(p, method, Parameters(method.options), a, o);
}

ConvergenceRow audit_convergence(const Problem& p, const IntegratorEntry& method,
                                 const Parameters& options, const AuditReference& a,
                                 const ConvergenceOptions& o) {
  ConvergenceRow row;
  row.problem = std::string(p.name());
  row.integrator = method.info.name;
  row.reference = a.ref.source;
  row.reference_floor = a.ref.floor;
  row.axis = method.info.adaptive ? "rtol" : "dt";
  auto probe = method.make(options);
  if (auto why = probe->not_applicable(p)) {
    row.status = "n/a";
    row.reason = *why;
    return row;
  }
  row.status = "ok";
  if (method.info.adaptive) {
    if (o.local) {
      row.status = "n/a";
      row.reason = "adaptive: no fixed step whose local error could be measured";
      return row;
    }
    for (double rtol : o.rtols) {
      Parameters opts = options;
      opts.set_value("rtol", rtol);
      opts.set_value("atol", rtol * 1e-3);
      auto integrator = method.make(opts);
      ConvergencePoint pt = measure(p, *integrator, a, o.samples, o.samples);
      pt.steps = 0;
      pt.dt = 0.0;
      pt.rtol = rtol;
      row.points.push_back(pt);
    }
    fit(row, o, true);
    return row;
  }
  row.expected_order = probe->expected_order(p) + (o.local ? 1 : 0);
  // Refine further (up to max_refinements) while the asymptotic range holds fewer than three
  // points and the errors are still above the floor: a first-order method on a fast
  // oscillator reaches error 1e-2 only at small h.
  for (int j = 0; j < o.max_refinements; ++j) {
    auto integrator = method.make(options);
    row.points.push_back(o.local ? measure_local(p, *integrator, a, o.n0 << j)
                                 : measure(p, *integrator, a, o.n0 << j, o.samples));
    if (j + 1 < o.refinements) continue;
    for (auto& pt : row.points) pt.used = pt.used_final = false;
    row.reason.clear();
    fit(row, o, false);
    const ConvergencePoint& last = row.points.back();
    const bool at_floor = last.status == RunStatus::ok && !last.used &&
                          last.error_max <= o.max_error;  // left out, and not pre-asymptotic
    if (row.observed_order_max || at_floor) break;
  }
  return row;
}

}  // namespace odestudy
