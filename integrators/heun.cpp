// Heun's method (explicit trapezoidal rule):
//
//   k1 = f(t, y),   k2 = f(t + h, y + h k1),   y_{k+1} = y_k + h/2 (k1 + k2)
//
// Order 2, two evaluations a step. Same stability polynomial as the midpoint rule,
// R(z) = 1 + z + z^2/2 (every two-stage order-2 explicit RK method has it).
#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/two_stage_rk.hpp"

namespace odestudy {

const IntegratorEntry& heun_entry() {
  static const MethodInfo info{"heun", 2, Family::explicit_rk, false,
                               "y+ = y + h/2 (f(t, y) + f(t + h, y + h f(t, y)))"};
  static const IntegratorEntry entry{
      info, {}, [](const Parameters&) { return std::make_unique<TwoStageRk>(info, 1.0); }};
  return entry;
}

}  // namespace odestudy
