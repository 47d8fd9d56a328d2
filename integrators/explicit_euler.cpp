// Explicit Euler (the notes' "explizite Euler-Integration"):
//
//   y_{k+1} = y_k + h f(t_k, y_k)
//
// Order 1, one evaluation a step. Amplification R(z) = 1 + z: stable on the disc |1 + z| <= 1,
// so on y' = -k y for h <= 2/k (oscillating for h > 1/k); on the rotating field (z = i omega h)
// |R| = sqrt(1 + (omega h)^2) > 1 for every h: Euler spirals outward at any step size.
#include "odestudy/integrators/registry.hpp"

namespace odestudy {

namespace {

class ExplicitEuler final : public Integrator {
 public:
  static const MethodInfo& method() {
    static const MethodInfo info{"explicit-euler", 1, Family::explicit_rk, false,
                                 "y+ = y + h f(t, y)"};
    return info;
  }
  const MethodInfo& info() const override { return method(); }
  void init(const Problem& /*p*/, double /*t0*/, const Vec& y0) override { k1_.resize(y0.size()); }
  StepStatus step(const Problem& p, double t, double h, Vec& y, StepStats& /*stats*/) override {
    p.rhs(t, y, k1_);  // k1 = f(t, y)
    y += h * k1_;      // y+ = y + h k1
    return StepStatus::ok;
  }

 private:
  Vec k1_;
};

}  // namespace

const IntegratorEntry& explicit_euler_entry() {
  return entry_for<ExplicitEuler>();
}

}  // namespace odestudy
