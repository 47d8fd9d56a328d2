// The cloth: an n x n grid of point masses joined by structural, shear and bend springs with
// dampers (lecture "Feder-Masse-Systeme"; X. Provot, "Deformation constraints in a mass-spring
// model to describe rigid cloth behavior", Graphics Interface 1995).
//
//   M x'' = f(x, v) = sum over springs of the notes' spring-damper force (problems/spring.hpp)
//                     + m g (0, 0, -1) per particle                         gravity
//                     - anchor_ks (x_p - x_p^rest) per particle              anchors
//                     + k_contact d n for particles inside the obstacle      contact (f_coll)
//
// Particle (i, j) has index p = i + n j and starts at rest at (i s, j s, 0), s = size/(n-1);
// every spring's rest length is its initial length divided by 1 + prestretch, so the cloth
// starts unstressed by default (prestretch = 0) and released under tension (> 0) or
// compression (< 0) otherwise. The total
// mass is spread evenly, m = mass / n^2. Pinned particles have inverse mass 0 (they are removed
// from the dynamics, not given a huge mass). y = [x; v], particle-major, 3 n^2 DOFs each.
//
// Invariants: energy = kinetic + springs + anchors + gravity (m g z) + contact (k d^2 / 2),
// conserved when kd = 0; total linear momentum sum m v, conserved when nothing external acts
// (pinned = none, g = 0, anchor_ks = 0, no contact): every spring's f_j = -f_i.
//
// Stiffness K = df/dx (eval_force_jacobians, apply_stiffness):
//   exact            springs + damper position terms + anchors + contact (not symmetric)
//   spring           the conservative forces: springs, anchors and contact (symmetric, the
//                    Hessian of minus the potential)
//   spring_definite  as `spring` with compressed springs' transverse term and the sphere's
//                    curvature term dropped, so that -K is positive semi-definite
// and D = df/dv from the dampers. Both share one block pattern built at construction.
//
// The kernels (force, K and D assembly, matrix-free K p) visit the springs in colours: a
// greedy colouring of the spring list such that no two springs of one colour share a
// particle. Within a colour the springs are independent, so OpenMP threads split a colour
// between them without atomics, and every particle receives its springs' contributions in
// the same order (colour by colour, grid order within a colour) whatever the number of
// threads: the results are bitwise identical to the serial ones. The springs are stored for
// this traversal as 32-byte records (two particle indices, k, kd, l0) in colour order.
//
// Defaults (n = 10, size 1 m, mass 1 kg, so m = 0.01 kg and s = 1/9 m; ks_structural = 1e4,
// ks_shear = 1e3, ks_bend = 1e2 N/m, kd = 1 N s/m, absolute law, g = 9.81 m/s^2, corners
// pinned, no anchors, no obstacle; t_end = 2 s). At rest the stiffest mode of M^-1 K has
// omega_max = 2.07e3 rad/s, so symplectic Euler / leapfrog / Verlet need h < 2 / omega_max =
// 9.7e-4 s (undamped; 8.0e-4 s with the default dampers, from the spectral radius of the step
// matrix). Explicit Euler needs h < 1.07e-4 s to keep the damped stiff modes inside its
// stability disc (|1 + h lambda| <= 1 over the spectrum of the first-order Jacobian) and is
// never strictly stable on the undamped transverse modes, which grow slowly, like
// exp(omega^2 h t / 2). Both limits lie in the notes' range 1e-4 .. 1e-3 s; test_cloth.cpp
// pins omega_max and the explicit Euler limit. The largest damping rate, the top eigenvalue
// of -M^-1 D, is 959 /s.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "odestudy/problems/cloth/grid.hpp"
#include "odestudy/problems/network/block_pattern.hpp"
#include "odestudy/problems/network/network_constraints.hpp"
#include "odestudy/problems/network/obstacle.hpp"
#include "odestudy/problems/problem.hpp"
#include "odestudy/problems/registry.hpp"
#include "odestudy/problems/spring.hpp"

namespace odestudy {

struct ClothSpring {
  Eigen::Index i = 0;  // particle indices
  Eigen::Index j = 0;
  Spring spring;  // stiffness of its type, damper kd, rest length, law
  SpringType type = SpringType::structural;
};

class Cloth final : public MechanicalProblem {
 public:
  // Throws InvalidParameter when the obstacle starts inside or against the cloth.
  explicit Cloth(const Parameters& p);

  std::string_view name() const override { return "cloth"; }
  Vec initial_state() const override;
  double default_t_end() const override { return 2.0; }
  std::optional<double> energy(CRef y) const override;
  std::optional<Vec> momentum(CRef y) const override;
  std::optional<double> penetration(CRef y) const override;
  // A tenth of the sphere's radius, or of the cloth's edge length for a plane (which has no
  // length of its own): beyond it the penalty force has let a particle sink into the obstacle
  // by a visible part of the geometry.
  std::optional<PenetrationLimit> penetration_limit() const override;

  Eigen::Index dofs() const override { return rest_.size(); }
  const Vec& inverse_mass() const override { return inverse_mass_; }
  bool velocity_dependent() const override { return kd_ > 0.0; }
  bool has_force_jacobians() const override { return true; }
  void apply_stiffness(double t, CRef x, CRef v, Stiffness kind, CRef p, VRef out) const override;
  const Constraints* constraints() const override { return &constraints_; }

  Eigen::Index n() const { return n_; }
  double spacing() const { return spacing_; }
  double particle_mass() const { return particle_mass_; }
  const std::vector<ClothSpring>& springs() const { return springs_; }
  const std::vector<Eigen::Index>& pinned() const { return pinned_; }
  const Vec& rest_positions() const { return rest_; }
  const Obstacle& obstacle() const { return obstacle_; }
  double contact_stiffness() const { return k_contact_; }
  // The pattern every K and D of this cloth has.
  const SpMat& stiffness_pattern() const { return pattern_.pattern(); }
  // The number of spring colours (see the header comment).
  std::size_t colours() const { return colour_begin_.size() - 1; }

 protected:
  void eval_force(double t, CRef x, CRef v, VRef f) const override;
  void eval_force_jacobians(double t, CRef x, CRef v, SpMat* K, SpMat* D,
                            Stiffness kind) const override;

 private:
  // A spring as the kernels read it; k = ks / s of its law.
  struct PackedSpring {
    std::int32_t i = 0;
    std::int32_t j = 0;
    double k = 0.0;
    double kd = 0.0;
    double l0 = 0.0;
  };
  // body(s) for every packed spring s, colour after colour, a colour split between threads.
  template <class Body>
  void for_each_spring(const Body& body) const;
  // body(p) for every particle p, split between threads.
  template <class Body>
  void for_each_particle(const Body& body) const;
  // Greedy colouring of springs_ into packed_ and colour_begin_.
  void pack_springs();

  // K_ij of packed spring s for the requested kind.
  Mat3 pair_stiffness(const PackedSpring& s, CRef x, CRef v, Stiffness kind) const;
  // The diagonal block of particle p from anchors and contact; false if it is zero.
  bool particle_stiffness(Eigen::Index p, CRef x, Stiffness kind, Mat3& B) const;

  Eigen::Index n_ = 0;
  double spacing_ = 0.0;
  double particle_mass_ = 0.0;
  double g_ = 0.0;
  double kd_ = 0.0;
  double anchor_ks_ = 0.0;
  double k_contact_ = 0.0;
  double size_ = 0.0;
  Vec rest_;
  Vec inverse_mass_;
  std::vector<ClothSpring> springs_;
  std::vector<PackedSpring> packed_;       // in colour order
  std::vector<std::size_t> colour_begin_;  // colour c is packed_[colour_begin_[c] .. [c + 1])
  std::vector<Eigen::Index> pinned_;
  Obstacle obstacle_;
  BlockPattern pattern_;
  NetworkConstraints constraints_;
};

// The cloth's parameters, as the registry and the command line see them.
std::vector<ParameterSpec> cloth_parameters();
const ProblemEntry& cloth_entry();

}  // namespace odestudy
