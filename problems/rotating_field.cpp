#include "odestudy/problems/rotating_field.hpp"

#include <cmath>
#include <numbers>

namespace odestudy {

RotatingField::RotatingField(const Parameters& p)
    : Problem(p), omega_(p.real("omega")), inverse_mass_(Vec::Ones(1)) {}

Vec RotatingField::initial_state() const {
  return Vec::Unit(2, 0);
}

// One full revolution.
double RotatingField::default_t_end() const {
  return 2.0 * std::numbers::pi / omega_;
}

void RotatingField::eval_rhs(double /*t*/, CRef y, VRef dydt) const {
  dydt[0] = -omega_ * y[1];  // y1' = -omega y2
  dydt[1] = omega_ * y[0];   // y2' =  omega y1
}

void RotatingField::eval_jacobian(double /*t*/, CRef /*y*/, SpMat& J) const {
  assign_dense(J, (Eigen::Matrix2d() << 0.0, -omega_, omega_, 0.0).finished());
}

std::optional<Vec> RotatingField::exact(double t) const {
  Vec y(2);
  y << std::cos(omega_ * t), std::sin(omega_ * t);
  return y;
}

void RotatingField::split(CRef y, VRef x, VRef v) const {
  x[0] = y[0];
  v[0] = -omega_ * y[1];
}

void RotatingField::join(CRef x, CRef v, VRef y) const {
  y[0] = x[0];
  y[1] = -v[0] / omega_;
}

void RotatingField::eval_force(double /*t*/, CRef x, CRef /*v*/, VRef f) const {
  f[0] = -omega_ * omega_ * x[0];
}

void RotatingField::eval_force_jacobians(double /*t*/, CRef /*x*/, CRef /*v*/, SpMat* K, SpMat* D,
                                         Stiffness /*kind*/) const {
  if (K != nullptr) assign_dense(*K, Eigen::Matrix<double, 1, 1>::Constant(-omega_ * omega_));
  if (D != nullptr) assign_dense(*D, Eigen::Matrix<double, 1, 1>::Zero());
}

const ProblemEntry& rotating_field_entry() {
  static const ProblemEntry entry{
      "rotating-field",
      "y' = omega (-y2, y1); exact (cos omega t, sin omega t); x'' view x = y1, v = -omega y2",
      {ParameterSpec::positive("omega", 1.0, "angular velocity")},
      true,
      true,
      true,
      [](const Parameters& p) { return std::make_unique<RotatingField>(p); }};
  return entry;
}

}  // namespace odestudy
