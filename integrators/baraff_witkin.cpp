// baraff-witkin: linearized implicit Euler with implicit damping (D. Baraff and A. Witkin,
// "Large steps in cloth simulation", SIGGRAPH 1998, eq. (6)-(7)):
//
//   (M - h D - h^2 K) dv = h (f(x, v) + h K v),   v+ = v + dv,   x+ = x + h v+
//
// one Newton step of implicit Euler in both x and v (f(x+, v+) ~ f + K h v+ + D dv), K =
// df/dx (Stiffness::spring_definite by default), D = df/dv, solved by preconditioned CG
// (integrators/linearized_implicit.hpp, shared with implicit-euler-cg).
//
// Order 1. Stability: for a linear system with -K psd and -D psd, A = M - h D - h^2 K is SPD
// and every mode is damped, |R| <= 1 for all h > 0 (unconditionally stable, like implicit
// Euler on the test equation), including the stiff dampers that limit implicit-euler-cg. It
// damps numerically as implicit Euler does. Needs the mechanical view and force Jacobians.
#include "odestudy/integrators/linearized_implicit.hpp"
#include "odestudy/integrators/registry.hpp"

namespace odestudy {

const IntegratorEntry& baraff_witkin_entry() {
  static const IntegratorEntry entry{
      MethodInfo{"baraff-witkin", 1, Family::implicit, false,
                 "Baraff-Witkin (M - h D - h^2 K) dv = h (f + h K v), CG solve"},
      linear_solve_option_specs(),
      [](const Parameters& options) -> std::unique_ptr<Integrator> {
        return std::make_unique<LinearizedImplicitEuler>(baraff_witkin_entry().info, true,
                                                         linear_solve_options(options));
      },
      [](const NetworkSize& size, const Parameters& options) {
        return linearized_implicit_bytes(size, linear_solve_options(options));
      }};
  return entry;
}

}  // namespace odestudy
