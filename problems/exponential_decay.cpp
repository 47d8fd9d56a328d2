#include "odestudy/problems/exponential_decay.hpp"

#include <cmath>

namespace odestudy {

ExponentialDecay::ExponentialDecay(const Parameters& p)
    : Problem(p), k_(p.real("k")), y0_(p.real("y0")) {}

Vec ExponentialDecay::initial_state() const {
  return Vec::Constant(1, y0_);
}

void ExponentialDecay::eval_rhs(double /*t*/, CRef y, VRef dydt) const {
  dydt[0] = -k_ * y[0];
}

void ExponentialDecay::eval_jacobian(double /*t*/, CRef /*y*/, SpMat& J) const {
  assign_dense(J, Eigen::Matrix<double, 1, 1>::Constant(-k_));
}

std::optional<Vec> ExponentialDecay::exact(double t) const {
  return Vec::Constant(1, y0_ * std::exp(-k_ * t));
}

const ProblemEntry& exponential_decay_entry() {
  static const ProblemEntry entry{
      "exponential-decay",
      "y' = -k y; exact y0 exp(-k t)",
      {ParameterSpec::positive("k", 1.0, "decay rate"),
       ParameterSpec::real("y0", 1.0, -1e300, 1e300, false, "initial value")},
      false,
      true,
      false,
      [](const Parameters& p) { return std::make_unique<ExponentialDecay>(p); }};
  return entry;
}

}  // namespace odestudy
