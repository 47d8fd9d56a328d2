// Two point masses joined by one spring with damper, exactly as in the notes ("Eine einzelne
// Feder (mit Dämpfer)"); the force law is problems/spring.hpp. In 3D:
//
//   m1 x1'' = f_1(x, v),   m2 x2'' = -f_1(x, v),   y = [x1 x2 v1 v2] (12 components).
//
// Initially x1 = 0, x2 = (l0 + stretch, 0, 0), v1 = 0, v2 = (0, spin, 0). A non-zero spin makes
// the motion two-dimensional and nonlinear (the spring rotates and stretches). `anchored`
// fixes mass 1 (inverse mass 0): the notes' overshooting example.
//
// Parameters (defaults): m1, m2 > 0 (1, 1); ks > 0 (10); kd >= 0 (0.5); l0 > 0 (1);
// stretch > -l0 (0.5); spin (0.5); law absolute|strain (absolute); anchored (false).
//
// Exact solution when the motion is one-dimensional (spin = 0): the stretch e = |x2 - x1| - l0
// obeys the damped harmonic oscillator  mu e'' + kd e' + k e = 0  with the reduced mass
// mu = 1 / (1/m1 + 1/m2) (mu = m2 when anchored) and k = ks (absolute) or ks/l0 (strain);
// under-, critically and over-damped cases are all handled. It is offered only while the
// spring provably never collapses (|e| stays below l0).
//
// Invariants: energy = kinetic + spring potential (consistent with the law), conserved when
// kd = 0; total momentum m1 v1 + m2 v2, conserved when the spring is free (not anchored).
#pragma once

#include "odestudy/problems/problem.hpp"
#include "odestudy/problems/registry.hpp"
#include "odestudy/problems/spring.hpp"

#include <utility>

namespace odestudy {

class DampedSpring final : public MechanicalProblem {
 public:
  explicit DampedSpring(const Parameters& p);
  std::string_view name() const override { return "damped-spring"; }
  Vec initial_state() const override;
  double default_t_end() const override { return 5.0; }
  std::optional<Vec> exact(double t) const override;
  std::optional<double> energy(CRef y) const override;
  std::optional<Vec> momentum(CRef y) const override;

  Eigen::Index dofs() const override { return 6; }
  const Vec& inverse_mass() const override { return inverse_mass_; }
  bool velocity_dependent() const override { return spring_.kd != 0.0; }
  bool has_force_jacobians() const override { return true; }

  const Spring& spring() const { return spring_; }
  // Natural angular frequency sqrt(k / mu) of the stretch oscillation.
  double natural_frequency() const;

 protected:
  void eval_force(double t, CRef x, CRef v, VRef f) const override;
  void eval_force_jacobians(double t, CRef x, CRef v, SpMat* K, SpMat* D,
                            Stiffness kind) const override;

 private:
  // e(t) and e'(t) of the one-dimensional exact solution.
  std::pair<double, double> stretch_at(double t) const;

  Spring spring_;
  double m1_, m2_, stretch_, spin_;
  bool anchored_;
  bool exact_valid_;
  Vec inverse_mass_;
};

}  // namespace odestudy
