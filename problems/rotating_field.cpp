#include "odestudy/problems/rotating_field.hpp"

#include <cmath>
#include <numbers>
#include <vector>

namespace odestudy {

namespace {

// Writes a matrix of the given size with one entry per column, (rows[c], c) = values[c], into
// M: the pattern is built on the first call (or a change of size) and refilled in place after.
void assign_one_per_column(SpMat& M, Eigen::Index size, const std::vector<Eigen::Index>& rows,
                           const Vec& values) {
  const Eigen::Index n = values.size();
  if (M.rows() != size || M.cols() != n || !M.isCompressed() || M.nonZeros() != n) {
    std::vector<Eigen::Triplet<double>> t;
    for (Eigen::Index c = 0; c < n; ++c) t.emplace_back(rows[static_cast<std::size_t>(c)], c, 1.0);
    M.resize(size, n);
    M.setFromTriplets(t.begin(), t.end());
    M.makeCompressed();
  }
  // One entry per column, columns in order: the values are stored in column order.
  Eigen::Map<Vec>(M.valuePtr(), n) = values;
}

}  // namespace

RotatingField::RotatingField(const Parameters& p) : Problem(p), omega_(p.real("omega")) {
  const long points = p.integer("points");
  const double radius = p.real("radius");
  y0_.resize(2 * points);
  for (long j = 0; j < points; ++j) {
    // One state: the centre itself; more: evenly on the circle about it.
    const double angle =
        2.0 * std::numbers::pi * static_cast<double>(j) / static_cast<double>(points);
    const double r = points > 1 ? radius : 0.0;
    y0_[2 * j] = p.real("y1") + r * std::cos(angle);
    y0_[2 * j + 1] = p.real("y2") + r * std::sin(angle);
  }
  inverse_mass_ = Vec::Ones(points);
}

// One full revolution.
double RotatingField::default_t_end() const {
  return 2.0 * std::numbers::pi / omega_;
}

void RotatingField::eval_rhs(double /*t*/, CRef y, VRef dydt) const {
  for (Eigen::Index j = 0; j < dofs(); ++j) {
    dydt[2 * j] = -omega_ * y[2 * j + 1];  // y1' = -omega y2
    dydt[2 * j + 1] = omega_ * y[2 * j];   // y2' =  omega y1
  }
}

// Block-diagonal, [[0, -omega], [omega, 0]] per copy: column 2j holds omega in row 2j + 1,
// column 2j + 1 holds -omega in row 2j.
void RotatingField::eval_jacobian(double /*t*/, CRef /*y*/, SpMat& J) const {
  const Eigen::Index n = 2 * dofs();
  std::vector<Eigen::Index> rows(static_cast<std::size_t>(n));
  Vec values(n);
  for (Eigen::Index c = 0; c < n; ++c) {
    rows[static_cast<std::size_t>(c)] = c % 2 == 0 ? c + 1 : c - 1;
    values[c] = c % 2 == 0 ? omega_ : -omega_;
  }
  assign_one_per_column(J, n, rows, values);
}

std::optional<Vec> RotatingField::exact(double t) const {
  const double c = std::cos(omega_ * t), s = std::sin(omega_ * t);
  Vec y(y0_.size());
  for (Eigen::Index j = 0; j < dofs(); ++j) {
    y[2 * j] = c * y0_[2 * j] - s * y0_[2 * j + 1];
    y[2 * j + 1] = s * y0_[2 * j] + c * y0_[2 * j + 1];
  }
  return y;
}

void RotatingField::split(CRef y, VRef x, VRef v) const {
  for (Eigen::Index j = 0; j < dofs(); ++j) {
    x[j] = y[2 * j];
    v[j] = -omega_ * y[2 * j + 1];
  }
}

void RotatingField::join(CRef x, CRef v, VRef y) const {
  for (Eigen::Index j = 0; j < dofs(); ++j) {
    y[2 * j] = x[j];
    y[2 * j + 1] = -v[j] / omega_;
  }
}

void RotatingField::eval_force(double /*t*/, CRef x, CRef /*v*/, VRef f) const {
  f = -omega_ * omega_ * x;
}

// K = -omega^2 I, D = 0 (stored with its diagonal pattern, so that K - D patterns agree).
void RotatingField::eval_force_jacobians(double /*t*/, CRef /*x*/, CRef /*v*/, SpMat* K, SpMat* D,
                                         Stiffness /*kind*/) const {
  const Eigen::Index n = dofs();
  std::vector<Eigen::Index> diagonal(static_cast<std::size_t>(n));
  for (Eigen::Index c = 0; c < n; ++c) diagonal[static_cast<std::size_t>(c)] = c;
  if (K != nullptr) assign_one_per_column(*K, n, diagonal, Vec::Constant(n, -omega_ * omega_));
  if (D != nullptr) assign_one_per_column(*D, n, diagonal, Vec::Zero(n));
}

const ProblemEntry& rotating_field_entry() {
  static const ProblemEntry entry{
      "rotating-field",
      "y' = omega (-y2, y1); exact: y(0) rotated by omega t; x'' view x = y1, v = -omega y2; "
      "points > 1: an ensemble of initial states on a circle",
      {ParameterSpec::positive("omega", 1.0, "angular velocity"),
       ParameterSpec::real("y1", 1.0, -1e300, 1e300, false, "initial y1 (centre of the ensemble)"),
       ParameterSpec::real("y2", 0.0, -1e300, 1e300, false, "initial y2 (centre of the ensemble)"),
       ParameterSpec::integer("points", 1, 1, 10000,
                              "initial states: 1 (y1, y2), or N copies started evenly on the "
                              "circle of the given radius about (y1, y2)"),
       ParameterSpec::positive("radius", 0.1, "radius of the ensemble's circle (points > 1)")},
      true,
      true,
      true,
      [](const Parameters& p) { return std::make_unique<RotatingField>(p); }};
  return entry;
}

}  // namespace odestudy
