// The classical Runge-Kutta method of order 4 (the notes: "der Standard-Integrator unter den
// expliziten Integrations-Schemata", four force evaluations a step):
//
//   k1 = f(t, y)                  k2 = f(t + h/2, y + h/2 k1)
//   k3 = f(t + h/2, y + h/2 k2)   k4 = f(t + h, y + h k3)
//   y_{k+1} = y_k + h/6 (k1 + 2 k2 + 2 k3 + k4)
//
// Order 4. R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24: real stability interval [-2.7853, 0],
// imaginary interval [-2 sqrt 2, 2 sqrt 2] (|R| < 1 inside: a slow inward spiral).
#include "odestudy/integrators/registry.hpp"

namespace odestudy {

namespace {

class Rk4 final : public Integrator {
 public:
  static const MethodInfo& method() {
    static const MethodInfo info{"rk4", 4, Family::explicit_rk, false,
                                 "classical Runge-Kutta, four stages"};
    return info;
  }
  const MethodInfo& info() const override { return method(); }
  void init(const Problem& /*p*/, double /*t0*/, const Vec& y0) override {
    for (Vec* v : {&k_, &sum_, &tmp_}) v->resize(y0.size());
  }
  // Four vectors live instead of six: k1 is written into sum, and each later stage's k is added
  // to sum = k1 + 2 k2 + 2 k3 + k4 in that order (the one-expression sum's, bit for bit).
  StepStatus step(const Problem& p, double t, double h, Vec& y, StepStats& /*stats*/) override {
    const double h2 = 0.5 * h;
    p.rhs(t, y, sum_);  // k1 = f(t, y), the sum's first term
    tmp_ = y + h2 * sum_;
    p.rhs(t + h2, tmp_, k_);  // k2 = f(t + h/2, y + h/2 k1)
    sum_ += 2.0 * k_;
    tmp_ = y + h2 * k_;
    p.rhs(t + h2, tmp_, k_);  // k3 = f(t + h/2, y + h/2 k2)
    sum_ += 2.0 * k_;
    tmp_ = y + h * k_;
    p.rhs(t + h, tmp_, k_);  // k4 = f(t + h, y + h k3)
    y += (h / 6.0) * (sum_ + k_);
    return StepStatus::ok;
  }

 private:
  Vec k_, sum_, tmp_;
};

}  // namespace

const IntegratorEntry& rk4_entry() {
  return entry_for<Rk4>();
}

}  // namespace odestudy
