// Explicit midpoint rule, the notes' "Runge-Kutta 2-ter Ordnung":
//
//   k1 = f(t, y),   k2 = f(t + h/2, y + h/2 k1),   y_{k+1} = y_k + h k2
//
// (in the notes' mechanical notation a1 = v, a2 = f(x, v)/m, b = the state at the half step,
// x+ = x + h b1, v+ = v + h b2). Order 2, two evaluations a step. R(z) = 1 + z + z^2/2:
// real stability interval [-2, 0]; on the imaginary axis |R| = sqrt(1 + (h omega)^4 / 4) > 1,
// a slow outward spiral on the rotating field.
#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/two_stage_rk.hpp"

namespace odestudy {

const IntegratorEntry& midpoint_entry() {
  static const MethodInfo info{"midpoint", 2, Family::explicit_rk, false,
                               "y+ = y + h f(t + h/2, y + h/2 f(t, y)) (the notes' RK2)"};
  static const IntegratorEntry entry{
      info, {}, [](const Parameters&) { return std::make_unique<TwoStageRk>(info, 0.5); }};
  return entry;
}

}  // namespace odestudy
