// Drag: one particle of a mechanical problem held at a moving target by a stiff spring while
// the mouse is down (odestudy serve). With the dragged particle p at x_p and the target X,
//
//   f_p += -k_drag (x_p - X),    K_pp += -k_drag I_3 (every kind of K),    V += k_drag |x_p - X|^2
//   / 2
//
// added to an inner mechanical problem M x'' = f(t, x, v) with y = [x; v], particle-major.
// The spring is zero-length and undamped: the problem's own dampers take out its oscillation
// about the target (with kd = 0 the particle keeps oscillating, as such a spring should).
//
// Stiffness: k_drag = m_p (omega_max / 8)^2 (drag_stiffness()), an eighth of the problem's
// fastest mode in the particle's own frequency. Adding k_drag / m_p to one diagonal entry of
// M^-1/2 (-K) M^-1/2 raises its largest eigenvalue omega_max^2 by at most (omega_max / 8)^2
// (Weyl's inequality), i.e. omega_max by at most 0.8 %: the stability limit the page shows stays
// valid while dragging, and the particle follows the mouse with a period of 16 pi / omega_max
// (7.6 ms on the 32 x 32 cloth).
//
// Counting: every force and Jacobian evaluation is counted once, by this problem (the inner
// problem counts its own too, but nobody reads those), so an integrator's cost on the wrapper
// is what it is on the inner problem. Steps that continue a previous one (velocity Verlet's
// stored force, Verlet's previous position) see a target that moved between frames one step
// late; the target is piecewise constant over a frame's steps.
//
// Mapping onto the spring network (problems/network/, planned): the drag is an extra
// per-particle force term with its force, its diagonal 3x3 block of K and its potential; once
// the network offers such terms this wrapper becomes one of them and goes away.
#pragma once

#include <memory>
#include <optional>

#include "odestudy/problems/problem.hpp"
#include "odestudy/problems/spring.hpp"

namespace odestudy::serve {

// Why p cannot be drawn and dragged as particles in 3D (no x'' view, DOFs not a multiple of 3,
// a state that is not [x; v]), or nullopt.
std::optional<std::string> not_particles(const Problem& p);

class DragProblem final : public MechanicalProblem {
 public:
  // inner must pass not_particles(); throws std::invalid_argument otherwise.
  explicit DragProblem(std::unique_ptr<Problem> inner);

  const Problem& inner() const { return *inner_; }
  Eigen::Index particles() const { return m_.dofs() / 3; }

  struct Drag {
    Eigen::Index particle = 0;
    Vec3 target = Vec3::Zero();
    double stiffness = 0.0;
  };
  // Holds particle `particle` at `target`; the caller has checked that the particle is free.
  void set_drag(const Drag& drag) { drag_ = drag; }
  void release() { drag_.reset(); }
  const std::optional<Drag>& drag() const { return drag_; }
  // m_p (omega / 8)^2 for particle p and the fastest mode's omega.
  double drag_stiffness(Eigen::Index particle, double omega) const;

  std::string_view name() const override { return inner_->name(); }
  Vec initial_state() const override { return inner_->initial_state(); }
  double default_t_end() const override { return inner_->default_t_end(); }
  std::optional<double> energy(CRef y) const override;
  std::optional<double> penetration(CRef y) const override { return inner_->penetration(y); }
  std::optional<PenetrationLimit> penetration_limit() const override {
    return inner_->penetration_limit();
  }

  Eigen::Index dofs() const override { return m_.dofs(); }
  const Vec& inverse_mass() const override { return m_.inverse_mass(); }
  bool velocity_dependent() const override { return m_.velocity_dependent(); }
  bool has_force_jacobians() const override { return m_.has_force_jacobians(); }
  void apply_stiffness(double t, CRef x, CRef v, Stiffness kind, CRef p, VRef out) const override;
  const Constraints* constraints() const override { return m_.constraints(); }

 protected:
  void eval_force(double t, CRef x, CRef v, VRef f) const override;
  void eval_force_jacobians(double t, CRef x, CRef v, SpMat* K, SpMat* D,
                            Stiffness kind) const override;

 private:
  std::unique_ptr<Problem> inner_;
  const MechanicalSystem& m_;
  std::optional<Drag> drag_;
};

}  // namespace odestudy::serve
