// Implicit (backward) Euler, the notes' "implizite Euler-Integration" on the full nonlinear
// step:
//
//   y_{k+1} = y_k + h f(t_{k+1}, y_{k+1})
//
// solved by Newton's method (integrators/stage_newton.hpp, theta = 1) with the analytic
// Jacobian where the problem gives one, finite differences otherwise, and a direct sparse LU.
// Order 1. R(z) = 1 / (1 - z): A-stable and L-stable, "unconditionally stable" as the notes
// say, but it damps: on the undamped oscillator |R(i omega h)| = 1 / sqrt(1 + (omega h)^2) per
// step (the rotating field spirals inward), the numerical damping the notes warn about.
// On y' = -k y one step multiplies by exactly 1 / (1 + k h).
#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/stage_newton.hpp"

namespace odestudy {

const IntegratorEntry& implicit_euler_entry() {
  static const MethodInfo info{"implicit-euler", 1, Family::implicit, false,
                               "y+ = y + h f(t + h, y+), Newton + sparse LU"};
  static const IntegratorEntry entry{info, StageNewton::options(), [](const Parameters& o) {
                                       return std::make_unique<ThetaMethod>(info, 1.0, o);
                                     }};
  return entry;
}

}  // namespace odestudy
