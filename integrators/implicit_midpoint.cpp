// The implicit midpoint rule,
//
//   y_{k+1} = y_k + h f(t_k + h/2, (y_k + y_{k+1}) / 2)
//
// solved by Newton's method (integrators/stage_newton.hpp, theta = 1/2). Order 2, symplectic
// (it conserves every quadratic invariant exactly: the radius of the rotating field, the
// energy of a linear oscillator) and A-stable: R(z) = (1 + z/2) / (1 - z/2), |R(i w)| = 1.
// The counterpoint to implicit Euler: unconditionally stable without numerical damping, at
// the price of a phase error and no damping of stiff high-frequency modes.
#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/stage_newton.hpp"

namespace odestudy {

const IntegratorEntry& implicit_midpoint_entry() {
  static const MethodInfo info{"implicit-midpoint", 2, Family::implicit, false,
                               "y+ = y + h f(t + h/2, (y + y+)/2), Newton + sparse LU"};
  static const IntegratorEntry entry{info, StageNewton::options(), [](const Parameters& o) {
                                       return std::make_unique<ThetaMethod>(info, 0.5, o);
                                     }};
  return entry;
}

}  // namespace odestudy
