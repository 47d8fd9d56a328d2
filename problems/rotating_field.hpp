// The rotating field, the notes' illustration of error accumulation ("Euler läuft in
// Spiralen nach außen, egal wie klein die Schrittweite gewählt wird"):
//
//   y' = omega (-y2, y1),   y(0) = (y1_0, y2_0) = (1, 0) by default,
//   exact: y(t) = rotation by omega t of y(0) (from (1, 0): (cos omega t, sin omega t)).
//
// Invariant: the radius squared y1^2 + y2^2 (reported as the energy). The eigenvalues are
// +-i omega: explicit Euler multiplies the radius by sqrt(1 + (omega h)^2) every step.
//
// Mechanical view: it is the unit oscillator in disguise. With x = y1 and v = -omega y2,
// x' = v and v' = -omega^2 x, so M = 1 and f(x) = -omega^2 x; the radius squared is
// x^2 + v^2 / omega^2. Second-order (Verlet-type) methods run on this view.
//
// An ensemble of initial states (points = N > 1): N uncoupled copies of the field, started
// evenly on the circle of the given radius about (y1_0, y2_0), y = (y1, y2 of copy 0, y1, y2
// of copy 1, ...); the x'' view has one DOF per copy. A method that is linear on this
// problem maps the polygon of the N states to a polygon whose area is multiplied every step by
// the determinant of its one-step matrix: 1 + (omega h)^2 for explicit Euler, 1 / (1 + (omega
// h)^2) for implicit Euler, 1 for the symplectic methods and implicit midpoint (area
// preservation is what makes a map symplectic in one degree of freedom). The invariant is then
// the sum of the copies' radii squared.
#pragma once

#include "odestudy/problems/problem.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {

class RotatingField final : public Problem, public MechanicalSystem {
 public:
  explicit RotatingField(const Parameters& p);
  std::string_view name() const override { return "rotating-field"; }
  Vec initial_state() const override { return y0_; }
  double default_t_end() const override;
  bool has_jacobian() const override { return true; }
  std::optional<Vec> exact(double t) const override;
  std::optional<double> energy(CRef y) const override { return y.squaredNorm(); }
  const MechanicalSystem* mechanical() const override { return this; }

  // The x'' view.
  Eigen::Index dofs() const override { return inverse_mass_.size(); }
  const Vec& inverse_mass() const override { return inverse_mass_; }
  bool velocity_dependent() const override { return false; }
  bool has_force_jacobians() const override { return true; }
  void split(CRef y, VRef x, VRef v) const override;
  void join(CRef x, CRef v, VRef y) const override;
  const Problem& owner() const override { return *this; }

 protected:
  void eval_rhs(double t, CRef y, VRef dydt) const override;
  void eval_jacobian(double t, CRef y, SpMat& J) const override;
  void eval_force(double t, CRef x, CRef v, VRef f) const override;
  void eval_force_jacobians(double t, CRef x, CRef v, SpMat* K, SpMat* D,
                            Stiffness kind) const override;

 private:
  double omega_;
  Vec y0_;  // the initial states, copy-major
  Vec inverse_mass_;
};

}  // namespace odestudy
