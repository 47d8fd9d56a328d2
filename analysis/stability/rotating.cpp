// Test `rotating`: the rotating field y' = omega (-y2, y1) (omega = 1), on which the notes'
// explicit Euler spirals outward at every step: log r(T) / T over ten revolutions at steps
// from 2.5 to 0.001, measured beside the growth of the method's exact linear map,
// |R(i omega h)| per step, and the fraction of steps that spiral outward.
#include <fmt/format.h>

#include <algorithm>

#include "odestudy/analysis/energy.hpp"
#include "odestudy/analysis/stability/support.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy::stability {

std::vector<StabilityRow> rotating_rows(const IntegratorEntry& method, const StabilityOptions& o) {
  constexpr StabilityTest test = StabilityTest::rotating;
  auto field = make_problem("rotating-field", {"omega=1"});
  if (auto why = not_measurable(method, *field)) return {na_row(test, method, *why)};
  auto integrator = method.make(Parameters(method.options));
  const StabilityTheory* theory = theory_of(method);
  // Ten revolutions, or fewer when that would take more than max_steps (Euler's growth
  // (omega h)^2 / 2 per step still stands far above round-off then).
  const double revolutions = 20.0 * kPi;
  const long max_steps = o.quick ? 2000 : 10000;
  const std::vector<double> sweep = o.quick ? std::vector<double>{2.5, 1.0, 0.1, 0.01}
                                            : std::vector<double>{2.5, 1.0, 0.5, 0.1, 0.01, 0.001};
  const auto verdict = [](Behaviour b) {
    return b == Behaviour::growing ? "outward" : b == Behaviour::decaying ? "inward" : "bounded";
  };
  std::vector<StabilityRow> rows;
  int outward = 0, outward_theory = 0;
  for (double nominal : sweep) {
    const long steps = std::min(max_steps, std::lround(revolutions / nominal));
    const double t_end = static_cast<double>(steps) * nominal;
    const double h = nominal;
    Trend trend(0.0, t_end);
    double log_r = 0.0, t_last = 0.0;
    const RunResult r = integrate(*field, *integrator, RunSpec{0.0, t_end, steps},
                                  [&](long, double t, const Vec& y) {
                                    log_r = std::log(y.norm());
                                    trend.add(t, log_r);
                                    t_last = t;
                                  });
    const double floor = roundoff_floor(steps);
    const Behaviour measured =
        r.status == RunStatus::diverged ? Behaviour::growing : trend.behaviour(floor);
    StabilityRow row = make_row(test, method, "log(r(T))/T");
    if (t_last > 0.0) row.measured = log_r / t_last;
    row.parameters = {{"dt", h}, {"omega_h", h}, {"t_end", t_end}};
    row.note = fmt::format("measured: {}", verdict(measured));
    outward += measured == Behaviour::growing;
    if (theory && theory->undamped_mode) {
      // The radius of the exact linear map grows by |lambda| a step.
      const double per_step = std::log(std::abs(theory->undamped_mode(h)));
      row.theory = per_step / h;
      const double total = per_step * static_cast<double>(steps);
      const Behaviour expected = total > floor    ? Behaviour::growing
                                 : total < -floor ? Behaviour::decaying
                                                  : Behaviour::bounded;
      outward_theory += expected == Behaviour::growing;
      row.note += fmt::format("; theory: {}", verdict(expected));
    }
    if (r.status != RunStatus::ok) row.note += "; " + r.message;
    rows.push_back(std::move(row));
  }
  StabilityRow summary = make_row(test, method, "fraction of dt spiralling outward");
  const auto n = static_cast<double>(sweep.size());
  summary.measured = outward / n;
  if (theory && theory->undamped_mode) summary.theory = outward_theory / n;
  summary.parameters = {{"dt_count", n}, {"max_steps", static_cast<double>(max_steps)}};
  summary.note = outward == static_cast<int>(sweep.size())
                     ? "spirals outward at every step size"
                     : "does not spiral outward at every step size";
  rows.push_back(std::move(summary));
  return rows;
}

}  // namespace odestudy::stability
