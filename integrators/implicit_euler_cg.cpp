// implicit-euler-cg: the notes' linearized implicit Euler (lecture "Feder-Masse-Systeme",
// "Implizite Integration", "Lösungsverfahren"):
//
//   (M - h^2 K) v+ = M v + h f(x, v),   x+ = x + h v+
//
// one Newton step of implicit Euler on x (f(x+) ~ f(x) + K h v+), with the dampers taken
// explicitly at v. Solved as the equivalent (M - h^2 K) dv = h (f + h K v), v+ = v + dv, by
// preconditioned CG (integrators/linearized_implicit.hpp), K = Stiffness::spring_definite by
// default.
//
// Order 1. Stability: for an undamped linear spring system (K constant, -K psd) the step is
// v+ = (I - h^2 M^-1 K)^-1 (v + h M^-1 K x): every mode has amplification |R| =
// 1/sqrt(1 + h^2 omega^2) < 1, unconditionally stable and numerically damped (the notes'
// "unerwünschte Dämpfung"). The explicit damper term restricts h roughly to h c < 2 for the
// largest damping rate c, the top eigenvalue of -M^-1 D (about 10 kd / m on a grid, 959 /s
// for the default cloth, so h < ~2e-3 s there); baraff-witkin removes that limit. Needs the
// mechanical view and force Jacobians.
#include "odestudy/integrators/linearized_implicit.hpp"
#include "odestudy/integrators/registry.hpp"

namespace odestudy {

const IntegratorEntry& implicit_euler_cg_entry() {
  static const IntegratorEntry entry{
      MethodInfo{"implicit-euler-cg", 1, Family::implicit, false,
                 "linearized implicit Euler (M - h^2 K) v+ = M v + h f, CG solve"},
      linear_solve_option_specs(),
      [](const Parameters& options) -> std::unique_ptr<Integrator> {
        return std::make_unique<LinearizedImplicitEuler>(implicit_euler_cg_entry().info, false,
                                                         linear_solve_options(options));
      },
      [](const NetworkSize& size, const Parameters& options) {
        return linearized_implicit_bytes(size, linear_solve_options(options));
      }};
  return entry;
}

}  // namespace odestudy
