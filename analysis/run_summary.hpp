// One run with its observables: the error against the exact solution (final and max over all
// steps), the energy (its change where the problem dissipates, its error against what it
// should be), the momentum drift, and the deepest penetration into an obstacle (with a
// warning past the problem's penetration limit), where the problem defines them.
//
// Which problems dissipate: a mechanical system whose force depends on the velocity. In a
// mass-spring system only the dampers do, f_i = kd ((v_j - v_i) . r) r, whose power
// -kd ((v_j - v_i) . r)^2 is never positive: the energy falls, and E_final - E_0 is the loss
// the physics asks for, not an error. The energy's error is then measured against the energy
// of the exact solution, where there is one; a conservative problem's against E_0.
#pragma once

#include <optional>

#include "odestudy/analysis/driver.hpp"

namespace odestudy {

// Does p lose energy physically (see above)?
bool dissipates(const Problem& p);

// What the energy error is measured against.
enum class EnergyReference { initial, exact };

struct RunSummary {
  RunResult result;
  Vec initial_state;
  std::optional<double> error_final, error_max;  // mixed-max norm vs exact
  std::optional<double> energy_initial, energy_final;
  bool energy_dissipative = false;  // dissipates(p): E_final - E_0 is a physical change
  // max_k |E_k - E_ref(t_k)| / |E_0|, absolute when E_0 = 0 (energy_relative says which):
  // E_ref = E_0 for a conservative problem, the exact solution's energy for a dissipative
  // one that has an exact solution; none for a dissipative problem without.
  std::optional<double> energy_max_error;
  std::optional<EnergyReference> energy_reference;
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
