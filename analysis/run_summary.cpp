#include "odestudy/analysis/run_summary.hpp"

#include <fmt/format.h>

#include <cmath>

#include "odestudy/analysis/norms.hpp"

namespace odestudy {

bool dissipates(const Problem& p) {
  const MechanicalSystem* m = p.mechanical();
  return m != nullptr && m->velocity_dependent();
}

RunSummary run_with_summary(const Problem& p, Integrator& integrator, const RunSpec& spec,
                            const Observer& extra) {
  RunSummary s;
  s.initial_state = p.initial_state();
  const bool has_exact = p.exact(spec.t0).has_value();
  const auto e0 = p.energy(s.initial_state);
  const auto p0 = p.momentum(s.initial_state);
  if (e0) {
    s.energy_initial = e0;
    s.energy_final = e0;
    s.energy_relative = *e0 != 0.0;
    s.energy_dissipative = dissipates(p);
    if (!s.energy_dissipative) {
      s.energy_reference = EnergyReference::initial;
    } else if (has_exact) {
      s.energy_reference = EnergyReference::exact;
    }
    if (s.energy_reference) s.energy_max_error = 0.0;
  }
  if (p0) s.momentum_max_drift = 0.0;
  if (p.penetration(s.initial_state)) s.max_penetration = 0.0;
  const auto limit = p.penetration_limit();
  if (limit) s.penetration_limit = limit->depth;
  long deepest_step = 0;
  double deepest_t = spec.t0;
  if (has_exact) s.error_max = 0.0;
  const double scale = e0 && *e0 != 0.0 ? std::abs(*e0) : 1.0;
  s.result = integrate(p, integrator, spec, [&](long k, double t, const Vec& y) {
    std::optional<Vec> exact;
    if (has_exact) {
      exact = p.exact(t);
      const double e = mixed_error(y, *exact);
      s.error_max = std::max(*s.error_max, e);
      s.error_final = e;
    }
    if (e0) {
      const double e = *p.energy(y);
      s.energy_final = e;
      if (s.energy_reference) {
        const double e_ref =
            *s.energy_reference == EnergyReference::exact ? *p.energy(*exact) : *e0;
        s.energy_max_error = std::max(*s.energy_max_error, std::abs(e - e_ref) / scale);
      }
    }
    if (p0) {
      s.momentum_max_drift =
          std::max(*s.momentum_max_drift, (*p.momentum(y) - *p0).lpNorm<Eigen::Infinity>());
    }
    if (s.max_penetration) {
      const double depth = *p.penetration(y);
      if (depth > *s.max_penetration) {
        s.max_penetration = depth;
        deepest_step = k;
        deepest_t = t;
      }
    }
    if (extra) extra(k, t, y);
  });
  if (limit && s.max_penetration && *s.max_penetration > limit->depth) {
    s.deep_penetration = true;
    // A diverged or failed run keeps its own message; its depths mean little anyway.
    if (s.result.status == RunStatus::ok)
      s.result.message = fmt::format(
          "deep penetration: a particle sank {:.3g} m into the obstacle at step {} (t = {:g}), "
          "more than {:.3g} m ({}); the contact is not resolved: use a smaller dt or a larger "
          "k_contact",
          *s.max_penetration, deepest_step, deepest_t, limit->depth, limit->basis);
  }
  return s;
}

}  // namespace odestudy
