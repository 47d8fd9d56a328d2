// Explicit midpoint rule, the notes' "Runge-Kutta 2-ter Ordnung":
//
//   k1 = f(t, y),   k2 = f(t + h/2, y + h/2 k1),   y_{k+1} = y_k + h k2
//
// (in the notes' mechanical notation a1 = v, a2 = f(x, v)/m, b = the state at the half step,
// x+ = x + h b1, v+ = v + h b2). Order 2, two evaluations a step. R(z) = 1 + z + z^2/2:
// real stability interval [-2, 0]; on the imaginary axis |R| = sqrt(1 + (h omega)^4 / 4) > 1,
// a slow outward spiral on the rotating field.
#include "integrators/registry.hpp"

namespace odestudy {

namespace {

class Midpoint final : public Integrator {
 public:
  static const MethodInfo& method() {
    static const MethodInfo info{"midpoint", 2, Family::explicit_rk, false,
                                 "y+ = y + h f(t + h/2, y + h/2 f(t, y)) (the notes' RK2)"};
    return info;
  }
  const MethodInfo& info() const override { return method(); }
  void init(const Problem& /*p*/, double /*t0*/, const Vec& y0) override {
    k1_.resize(y0.size());
    k2_.resize(y0.size());
    tmp_.resize(y0.size());
  }
  StepStatus step(const Problem& p, double t, double h, Vec& y, StepStats& /*stats*/) override {
    p.rhs(t, y, k1_);               // k1 = f(t, y)
    tmp_ = y + 0.5 * h * k1_;       // y + h/2 k1
    p.rhs(t + 0.5 * h, tmp_, k2_);  // k2 = f(t + h/2, y + h/2 k1)
    y += h * k2_;                   // y+ = y + h k2
    return StepStatus::ok;
  }

 private:
  Vec k1_, k2_, tmp_;
};

}  // namespace

const IntegratorEntry& midpoint_entry() {
  return entry_for<Midpoint>();
}

}  // namespace odestudy
