// Velocity Verlet (kick-drift-kick):
//
//   v_{k+1/2} = v_k + h/2 a_k
//   x_{k+1}   = x_k + h v_{k+1/2}
//   a_{k+1}   = M^{-1} f(t_{k+1}, x_{k+1}, w)
//   v_{k+1}   = v_{k+1/2} + h/2 a_{k+1}
//
// Order 2, symplectic and time-reversible for conservative forces (energy error bounded,
// O(h^2)); stable on x'' = -omega^2 x for omega h <= 2. One new force evaluation a step: a_{k+1}
// is kept and reused as a_k of the next step (only the very first step, or a step that does
// not continue the previous one, evaluates a_k).
//
// Velocity-dependent forces (damping): the end-of-step velocity is not known when a_{k+1} is
// evaluated. Using w = v_{k+1/2} would make the force O(h) wrong and the method first order;
// instead w = v_k + h a_k, an Euler predictor of v_{k+1} accurate to O(h^2), which keeps the
// method second order at one evaluation a step (the convergence audit measures it). Without
// damping w plays no role and the method is the classical one.
#include "odestudy/integrators/mechanical_method.hpp"
#include "odestudy/integrators/registry.hpp"

namespace odestudy {

namespace {

class VelocityVerlet final : public MechanicalMethod {
 public:
  static const MethodInfo& method() {
    static const MethodInfo info{"velocity-verlet", 2, Family::symplectic, false,
                                 "kick-drift-kick; one new force a step"};
    return info;
  }
  const MethodInfo& info() const override { return method(); }
  StepStatus step(const Problem& p, double t, double h, Vec& y, StepStats& /*stats*/) override {
    const MechanicalSystem& m = system(p);
    // The stored a_ belongs to y only if y is what the last step returned (h is irrelevant).
    const bool reuse = continues(y);
    m.split(y, x_, v_);
    if (!reuse) m.acceleration(t, x_, v_, a_);  // a_k
    Vec& v_half = w1_;
    Vec& w = w2_;
    v_half = v_ + 0.5 * h * a_;  // v_{k+1/2} = v_k + h/2 a_k
    if (m.velocity_dependent()) {
      w = v_ + h * a_;  // predictor of v_{k+1}, O(h^2)
    } else {
      w = v_half;
    }
    x_ += h * v_half;                  // x_{k+1} = x_k + h v_{k+1/2}
    m.acceleration(t + h, x_, w, a_);  // a_{k+1}
    v_ = v_half + 0.5 * h * a_;        // v_{k+1} = v_{k+1/2} + h/2 a_{k+1}
    m.join(x_, v_, y);
    remember(y, h);
    return StepStatus::ok;
  }
};

}  // namespace

const IntegratorEntry& velocity_verlet_entry() {
  return entry_for<VelocityVerlet>();
}

}  // namespace odestudy
