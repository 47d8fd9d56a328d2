// One run with its observables: the error against the exact solution (final and max over all
// steps), the energy error, the momentum drift, and the deepest penetration into an obstacle
// (with a warning past the problem's penetration limit), where the problem defines them.
#pragma once

#include <optional>

#include "odestudy/analysis/driver.hpp"

namespace odestudy {

struct RunSummary {
  RunResult result;
  Vec initial_state;
  std::optional<double> error_final, error_max;  // mixed-max norm vs exact
  std::optional<double> energy_initial, energy_final;
  // max_k |E_k - E_0| / |E_0|; absolute when E_0 = 0 (energy_relative says which).
  std::optional<double> energy_max_error;
  bool energy_relative = true;
  std::optional<double> momentum_max_drift;  // max_k |P_k - P_0|_inf
  std::optional<double> max_penetration;     // deepest penetration into an obstacle
  // The problem's penetration limit, and whether the run went deeper: then the result's
  // message (status still ok: the integration itself finished) says by how much, where and
  // what to change.
  std::optional<double> penetration_limit;
  bool deep_penetration = false;
};

RunSummary run_with_summary(const Problem& p, Integrator& integrator, const RunSpec& spec,
                            const Observer& extra = {});

}  // namespace odestudy
