// Symplectic (semi-implicit) Euler: the velocity first, then the position with the new
// velocity,
//
//   v_{k+1} = v_k + h M^{-1} f(t_k, x_k, v_k),   x_{k+1} = x_k + h v_{k+1}
//
// Order 1, one force evaluation a step. Symplectic for conservative forces: the energy error
// stays bounded (O(h)) instead of drifting. On the oscillator x'' = -omega^2 x the one-step
// map has determinant 1 and is stable for omega h <= 2. With damping the force is taken at
// v_k (explicit in v); the method stays first order and is no longer symplectic.
#include "odestudy/integrators/mechanical_method.hpp"
#include "odestudy/integrators/registry.hpp"

namespace odestudy {

namespace {

class SymplecticEuler final : public MechanicalMethod {
 public:
  static const MethodInfo& method() {
    static const MethodInfo info{"symplectic-euler", 1, Family::symplectic, false,
                                 "v+ = v + h a(x, v), x+ = x + h v+"};
    return info;
  }
  const MethodInfo& info() const override { return method(); }
  StepStatus step(const Problem& p, double t, double h, Vec& y, StepStats& /*stats*/) override {
    const MechanicalSystem& m = system(p);
    m.split(y, x_, v_);
    m.acceleration(t, x_, v_, a_);  // a = M^{-1} f(t, x, v)
    v_ += h * a_;                   // v+ = v + h a
    x_ += h * v_;                   // x+ = x + h v+
    m.join(x_, v_, y);
    return StepStatus::ok;
  }
};

}  // namespace

const IntegratorEntry& symplectic_euler_entry() {
  return entry_for<SymplecticEuler>();
}

}  // namespace odestudy
