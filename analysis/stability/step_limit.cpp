// The largest stable step of a method on a mechanical problem, by bisection on real runs
// (largest_stable_step), and the step-limit studies built on it (step_limit_rows): at each of
// a study's points the measured h_max beside the prediction oscillator_limit(zeta_max) /
// omega_max from the fastest mode (analysis/spectrum.hpp, Spectra), and the fitted exponents of
// h_max in the quantities the points vary.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "odestudy/analysis/fit.hpp"
#include "odestudy/analysis/stability/support.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {

namespace {

// max(|E0|, |f(x0, v0)|_1 diam(x0)): the work the initial forces could do across the system.
double energy_scale(const Problem& p, double e0) {
  const MechanicalSystem& m = *p.mechanical();
  const Eigen::Index n = m.dofs();
  Vec x(n), v(n), f(n);
  m.split(p.initial_state(), x, v);
  m.force(0.0, x, v, f);
  double diameter = x.maxCoeff() - x.minCoeff();
  if (n % 3 == 0) {  // particles in 3D: the diagonal of their bounding box
    const Eigen::Map<const Eigen::Matrix<double, 3, Eigen::Dynamic>> points(x.data(), 3, n / 3);
    diameter = (points.rowwise().maxCoeff() - points.rowwise().minCoeff()).norm();
  }
  return std::max(std::abs(e0), f.lpNorm<1>() * diameter);
}

}  // namespace

std::optional<double> predicted_step_limit(std::string_view integrator, const FastestMode& mode) {
  const StabilityTheory* theory = stability_theory(integrator);
  if (theory == nullptr || !theory->oscillator_limit) return std::nullopt;
  const auto limit = theory->oscillator_limit(mode.damping_ratio());
  if (!limit) return std::nullopt;
  return std::isinf(*limit) ? *limit : *limit / mode.omega;
}

StepLimit largest_stable_step(const Problem& p, const IntegratorEntry& method,
                              const StepLimitOptions& options) {
  StepLimit out;
  out.mode = fastest_mode(p);
  if (const auto limit = predicted_step_limit(method.info.name, out.mode)) {
    if (std::isinf(*limit)) {
      out.predicted_unconditional = true;
    } else {
      out.predicted = *limit;
    }
  }
  const auto e0 = p.energy(p.initial_state());
  if (!e0) throw std::invalid_argument(std::string(p.name()) + " has no energy");
  out.energy_scale = energy_scale(p, *e0);
  if (out.energy_scale == 0.0 || out.mode.omega == 0.0) {
    out.note = "the initial state is an equilibrium without stiffness; nothing to destabilize";
    return out;
  }
  const double bound = options.energy_factor * out.energy_scale;
  auto integrator = method.make(Parameters(method.options));
  const auto unstable_at = [&](double h) {
    ++out.runs;
    const auto steps = static_cast<long>(std::ceil(options.t_end / h));
    double worst = 0.0;
    const RunResult r = integrate(
        p, *integrator, RunSpec{0.0, static_cast<double>(steps) * h, steps},
        [&](long, double, const Vec& y) { worst = std::max(worst, std::abs(*p.energy(y) - *e0)); });
    return r.status != RunStatus::ok || !(worst <= bound);
  };
  // Bracket [lo, hi] (lo stable, hi unstable) by halving or doubling from the prediction.
  constexpr int kMaxBracketSteps = 20;
  const double guess =
      out.predicted && *out.predicted > 0.0 ? *out.predicted : 1.0 / out.mode.omega;
  double lo = guess, hi = guess;
  if (unstable_at(guess)) {
    for (lo = guess / 2.0; unstable_at(lo); lo /= 2.0) {
      hi = lo;
      if (guess / lo > std::exp2(kMaxBracketSteps)) {
        out.note = fmt::format("unstable down to dt = {:.3g}", lo);
        return out;
      }
    }
  } else {
    for (hi = 2.0 * guess; !unstable_at(hi); hi *= 2.0) {
      lo = hi;
      if (hi / guess > std::exp2(kMaxBracketSteps)) {
        out.note = fmt::format("stable up to dt = {:.3g}", lo);
        return out;
      }
    }
  }
  while (hi - lo > options.tolerance * lo) {
    const double mid = 0.5 * (lo + hi);
    (unstable_at(mid) ? hi : lo) = mid;
  }
  out.measured = lo;
  return out;
}

std::vector<StabilityRow> step_limit_rows(const StepLimitStudy& study,
                                          const IntegratorEntry& method,
                                          const StabilityOptions& o) {
  using namespace stability;
  const StabilityTest test = study.test;
  if (find_problem(study.problem) == nullptr)
    return {na_row(test, method, fmt::format("problem {} is not registered", study.problem))};
  if (method.info.adaptive) return {na_row(test, method, adaptive_reason(method.info))};
  if (method.info.family == Family::implicit)
    return {na_row(test, method,
                   "implicit method: unconditionally stable in theory, the largest step is "
                   "not bisected")};
  if (auto why = not_measurable(method, *make_problem(study.problem)))
    return {na_row(test, method, *why)};
  const StabilityTheory* theory = theory_of(method);

  std::vector<StabilityRow> rows;
  // Per fit: the abscissae, the measured and the predicted limits.
  struct Series {
    std::vector<double> x, measured, predicted;
  };
  std::vector<Series> series(study.fits.size());
  for (const StepLimitPoint& point : study.points) {
    auto problem = make_problem(study.problem, point.assignments);
    if (o.progress)
      o.progress(fmt::format("{} {}: {}", study.problem, method.info.name,
                             fmt::join(point.assignments, " ")));
    const Parameters& values = problem->parameters();
    std::vector<std::string> at;
    for (const std::string& name : study.reported)
      at.push_back(fmt::format("{}={:g}", name, values.real(name)));
    StabilityRow row = make_row(test, method, fmt::format("dt_max at {}", fmt::join(at, ", ")));
    const bool undamped = !problem->mechanical()->velocity_dependent();
    const StepLimit limit = [&] {
      const bool hopeless =
          undamped && theory && theory->oscillator_limit && theory->oscillator_limit(0.0) == 0.0;
      if (!hopeless) return largest_stable_step(*problem, method, study.options);
      StepLimit none;
      none.mode = fastest_mode(*problem);
      none.predicted = 0.0;
      none.note = fmt::format(
          "theory: |R(i y)| > 1 for every y > 0, unstable at every step on the undamped {}; "
          "not bisected",
          study.problem);
      return none;
    }();
    row.measured = limit.measured;
    row.theory = limit.predicted;
    row.theory_unconditional = limit.predicted_unconditional;
    if (limit.measured && limit.predicted && *limit.predicted > 0.0)
      row.ratio = *limit.measured / *limit.predicted;
    for (const std::string& name : study.reported)
      row.parameters.emplace_back(name, values.real(name));
    row.parameters.insert(row.parameters.end(), {{"omega_max", limit.mode.omega},
                                                 {"zeta_max", limit.mode.damping_ratio()},
                                                 {"t_end", study.options.t_end},
                                                 {"energy_factor", study.options.energy_factor},
                                                 {"energy_scale", limit.energy_scale}});
    row.note = limit.note.empty() ? fmt::format(
                                        "prediction: oscillator limit at zeta_max / "
                                        "omega_max ({}); {} runs",
                                        limit.mode.method, limit.runs)
                                  : limit.note;
    if (limit.measured && limit.predicted) {
      for (std::size_t f : point.fits) {
        series[f].x.push_back(values.real(study.fits[f].abscissa));
        series[f].measured.push_back(*limit.measured);
        series[f].predicted.push_back(*limit.predicted);
      }
    }
    rows.push_back(std::move(row));
  }
  // h_max ~ x^p, fitted to the measurements and to the predictions.
  for (std::size_t f = 0; f < study.fits.size(); ++f) {
    const Series& s = series[f];
    StabilityRow row = make_row(test, method, study.fits[f].quantity);
    if (auto fit = fit_loglog(s.x, s.measured)) row.measured = fit->slope;
    if (auto fit = fit_loglog(s.x, s.predicted)) row.theory = fit->slope;
    row.parameters = {{"points", static_cast<double>(s.x.size())}};
    row.note = s.x.size() < 2 ? "fewer than two measured points" : study.fits[f].note;
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace odestudy
