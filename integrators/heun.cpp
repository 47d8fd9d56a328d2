// Heun's method (explicit trapezoidal rule):
//
//   k1 = f(t, y),   k2 = f(t + h, y + h k1),   y_{k+1} = y_k + h/2 (k1 + k2)
//
// Order 2, two evaluations a step. Same stability polynomial as the midpoint rule,
// R(z) = 1 + z + z^2/2 (every two-stage order-2 explicit RK method has it).
#include "integrators/registry.hpp"

namespace odestudy {

namespace {

class Heun final : public Integrator {
 public:
  static const MethodInfo& method() {
    static const MethodInfo info{"heun", 2, Family::explicit_rk, false,
                                 "y+ = y + h/2 (f(t, y) + f(t + h, y + h f(t, y)))"};
    return info;
  }
  const MethodInfo& info() const override { return method(); }
  void init(const Problem& /*p*/, double /*t0*/, const Vec& y0) override {
    k1_.resize(y0.size());
    k2_.resize(y0.size());
    tmp_.resize(y0.size());
  }
  StepStatus step(const Problem& p, double t, double h, Vec& y, StepStats& /*stats*/) override {
    p.rhs(t, y, k1_);            // k1 = f(t, y)
    tmp_ = y + h * k1_;          // Euler predictor y + h k1
    p.rhs(t + h, tmp_, k2_);     // k2 = f(t + h, y + h k1)
    y += 0.5 * h * (k1_ + k2_);  // y+ = y + h/2 (k1 + k2)
    return StepStatus::ok;
  }

 private:
  Vec k1_, k2_, tmp_;
};

}  // namespace

const IntegratorEntry& heun_entry() {
  return entry_for<Heun>();
}

}  // namespace odestudy
