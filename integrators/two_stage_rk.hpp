// The explicit two-stage Runge-Kutta methods of order 2,
//
//   k1 = f(t, y),   k2 = f(t + alpha h, y + alpha h k1),   y+ = y + h (b1 k1 + b2 k2)
//
// with b2 = 1 / (2 alpha) and b1 = 1 - b2 (the order conditions b1 + b2 = 1, b2 alpha = 1/2).
// alpha = 1/2 is the midpoint rule, alpha = 1 Heun's method. All share the stability
// polynomial R(z) = 1 + z + z^2/2.
#pragma once

#include "odestudy/integrators/integrator.hpp"

namespace odestudy {

class TwoStageRk final : public Integrator {
 public:
  TwoStageRk(const MethodInfo& info, double alpha)
      : info_(info), alpha_(alpha), b2_(0.5 / alpha), b1_(1.0 - 0.5 / alpha) {}
  const MethodInfo& info() const override { return info_; }
  void init(const Problem& /*p*/, double /*t0*/, const Vec& y0) override {
    for (Vec* v : {&k1_, &k2_, &tmp_}) v->resize(y0.size());
  }
  StepStatus step(const Problem& p, double t, double h, Vec& y, StepStats& /*stats*/) override {
    p.rhs(t, y, k1_);                  // k1 = f(t, y)
    tmp_ = y + (alpha_ * h) * k1_;     // y + alpha h k1
    p.rhs(t + alpha_ * h, tmp_, k2_);  // k2 = f(t + alpha h, y + alpha h k1)
    if (b1_ == 0.0) {
      y += (b2_ * h) * k2_;  // midpoint: y+ = y + h k2
    } else {
      y += h * (b1_ * k1_ + b2_ * k2_);  // y+ = y + h (b1 k1 + b2 k2)
    }
    return StepStatus::ok;
  }

 private:
  const MethodInfo& info_;
  double alpha_, b2_, b1_;
  Vec k1_, k2_, tmp_;
};

}  // namespace odestudy
