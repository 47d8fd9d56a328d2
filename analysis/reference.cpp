#include "odestudy/analysis/reference.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "odestudy/analysis/norms.hpp"
#include "odestudy/integrators/sundials/cvode.hpp"

namespace odestudy {

namespace {

// Round-off of an exact solution evaluated in double precision: a few ulps of each component.
constexpr double kExactFloor = 4.0 * std::numeric_limits<double>::epsilon();
// Internal CVODE steps allowed between two output times; a reference may cross a long
// interval in one call.
constexpr long kReferenceMaxSteps = 10'000'000;

void check_times(double t0, const std::vector<double>& times) {
  if (!times.empty() && !(times.front() >= t0))
    throw std::invalid_argument(
        fmt::format("reference times must start at or after t0 = {}; got {}", t0, times.front()));
  if (!std::is_sorted(times.begin(), times.end()))
    throw std::invalid_argument("reference times must be non-decreasing");
}

std::vector<Vec> cvode_states(const Problem& p, double t0, const std::vector<double>& times,
                              double rtol) {
  Parameters options(cvode_bdf_entry().options);
  options.set_value("rtol", rtol);
  options.set_value("atol", rtol);
  options.set_value("max_steps", static_cast<double>(kReferenceMaxSteps));
  CvodeIntegrator cvode(CvodeMethod::bdf, options);
  Vec y = p.initial_state();
  cvode.init(p, t0, y);
  std::vector<Vec> states;
  states.reserve(times.size());
  double t = t0;
  for (double target : times) {
    StepStats stats;
    if (target > t) {
      if (cvode.step(p, t, target - t, y, stats) != StepStatus::ok)
        throw std::runtime_error(
            fmt::format("CVODE reference for {} (rtol {:g}) failed at t = {}: {}", p.name(), rtol,
                        t, stats.message));
      t = target;
    }
    states.push_back(y);
  }
  return states;
}

double max_difference(const std::vector<Vec>& a, const std::vector<Vec>& b) {
  double e = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) e = std::max(e, mixed_error(a[i], b[i]));
  return e;
}

EvalCounters since(const EvalCounters& before, const EvalCounters& now) {
  return {now.rhs - before.rhs, now.jacobian - before.jacobian};
}

}  // namespace

Reference cvode_reference(const Problem& p, double t0, const std::vector<double>& times,
                          double rtol) {
  check_times(t0, times);
  const EvalCounters before = p.counters();
  Reference r;
  r.times = times;
  r.source = "cvode-bdf";
  r.rtol = rtol;
  r.states = cvode_states(p, t0, times, rtol);
  // The floor: how far the states move when the tolerance is divided by ten.
  r.floor = max_difference(r.states, cvode_states(p, t0, times, rtol / 10.0));
  r.floor_method = "vs rtol/10 run";
  r.cost = since(before, p.counters());
  if (!times.empty() && p.exact(times.front())) {
    double e = 0.0;
    for (std::size_t i = 0; i < times.size(); ++i)
      e = std::max(e, mixed_error(r.states[i], p.exact(times[i]).value()));
    r.exact_error = e;
  }
  return r;
}

Reference make_reference(const Problem& p, double t0, const std::vector<double>& times,
                         double rtol) {
  if (!p.exact(t0)) return cvode_reference(p, t0, times, rtol);
  check_times(t0, times);
  Reference r;
  r.times = times;
  r.source = "exact";
  r.floor = kExactFloor;
  r.floor_method = "exact";
  r.states.reserve(times.size());
  for (double t : times) r.states.push_back(p.exact(t).value());
  return r;
}

}  // namespace odestudy
