// A spring network: point masses joined by springs with dampers (lecture "Feder-Masse-
// Systeme"), the physics that the cloth grid and a tetrahedral soft body share. The network
// knows nothing of how its particles are arranged: a builder (problems/cloth/ for the grid)
// hands it a NetworkDescription.
//
//   M x'' = f(x, v) = sum over springs of the notes' spring-damper force (problems/spring.hpp)
//                     + m_p g (0, 0, -1) per particle                       gravity
//                     - anchor_ks (x_p - x_p^rest) per particle              anchors
//                     + k_contact d n for particles inside the obstacle      contact (f_coll)
//                     + g_p(t, x_p, v_p) of further particle forces           (particle_force.hpp)
//
// Every particle has its own mass m_p (uniform on the cloth, from tet volumes on a soft body).
// Pinned particles have inverse mass 0 (they are removed from the dynamics, not given a huge
// mass). y = [x; v], particle-major, 3 N DOFs each.
//
// Invariants: energy = kinetic + springs + anchors + gravity (m_p g z_p) + contact (k d^2 / 2)
// + the particle forces' potentials, conserved when no spring is damped and nothing depends on
// t; total linear momentum sum m_p v_p, conserved when nothing external acts (no pins, g = 0,
// anchor_ks = 0, no contact, no particle force): every spring's f_j = -f_i.
//
// Stiffness K = df/dx (eval_force_jacobians, apply_stiffness):
//   exact            springs + damper position terms + anchors + contact (not symmetric)
//   spring           the conservative forces: springs, anchors and contact (symmetric, the
//                    Hessian of minus the potential)
//   spring_definite  as `spring` with compressed springs' transverse term and the sphere's
//                    curvature term dropped, so that -K is positive semi-definite
// and D = df/dv from the dampers; particle forces add their diagonal blocks to both. K and D
// share one block pattern built at construction (block_pattern.hpp): a 3x3 block per particle
// and a pair of blocks per spring, whatever the state.
//
// The kernels (force, K and D assembly, matrix-free K p) visit the springs in colours: a
// greedy colouring of the spring list such that no two springs of one colour share a
// particle. Within a colour the springs are independent, so OpenMP threads split a colour
// between them without atomics, and every particle receives its springs' contributions in
// the same order (colour by colour, list order within a colour) whatever the number of
// threads: the results are bitwise identical to the serial ones. The springs are stored for
// this traversal as 32-byte records (two particle indices, k, kd, l0) in colour order.
// Particle forces are evaluated after the kernels, on one thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "odestudy/problems/network/block_pattern.hpp"
#include "odestudy/problems/network/network_constraints.hpp"
#include "odestudy/problems/network/obstacle.hpp"
#include "odestudy/problems/network/particle_force.hpp"
#include "odestudy/problems/problem.hpp"
#include "odestudy/problems/spring.hpp"

namespace odestudy {

struct NetworkSpring {
  Eigen::Index i = 0;  // particle indices
  Eigen::Index j = 0;
  Spring spring;  // stiffness, damper kd, rest length, law
  int group = 0;  // index into NetworkDescription::groups
};

// What a builder hands the network. Particle p has position rest_positions.segment<3>(3 p).
struct NetworkDescription {
  std::string name;            // the problem's name
  double default_t_end = 1.0;  // [s]
  Vec rest_positions;          // 3 per particle: the anchors' targets
  Vec initial_positions;       // 3 per particle, or empty: the rest positions
  Vec initial_velocities;      // 3 per particle, or empty: at rest
  Vec masses;                  // one per particle [kg], > 0 (pinned particles' too)
  std::vector<NetworkSpring> springs;
  std::vector<std::string> groups;   // names of the spring groups, e.g. structural, shear, bend
  std::vector<Eigen::Index> pinned;  // in increasing order; they stay at their initial positions
  std::vector<DistanceLink> links;   // what the constraint projection enforces
  double g = 0.0;                    // gravity along -z [m/s^2]
  double anchor_ks = 0.0;            // a spring from every particle to its rest position [N/m]
  Obstacle obstacle;
  double contact_stiffness = 0.0;  // k_contact [N/m]
  // The length the projection measures pin and obstacle violations against (the cloth's
  // spacing).
  double length_scale = 1.0;
  // A plane has no length of its own: its penetration limit is a tenth of this size, named in
  // words (the cloth's "the cloth size", its edge length).
  double size = 1.0;
  std::string size_name = "the size";
};

class SpringNetwork : public MechanicalProblem {
 public:
  // Throws std::invalid_argument when the description is inconsistent (sizes, indices, a mass
  // or rest length that is not positive).
  SpringNetwork(Parameters p, NetworkDescription d);

  std::string_view name() const override { return d_.name; }
  Vec initial_state() const override;
  double default_t_end() const override { return d_.default_t_end; }
  std::optional<double> energy(CRef y) const override;
  std::optional<Vec> momentum(CRef y) const override;
  std::optional<double> penetration(CRef y) const override;
  // A tenth of the sphere's radius, or of the description's size for a plane: beyond it the
  // penalty force has let a particle sink into the obstacle by a visible part of the geometry.
  std::optional<PenetrationLimit> penetration_limit() const override;

  Eigen::Index dofs() const override { return d_.rest_positions.size(); }
  const Vec& inverse_mass() const override { return inverse_mass_; }
  bool velocity_dependent() const override;
  bool has_force_jacobians() const override { return true; }
  void apply_stiffness(double t, CRef x, CRef v, Stiffness kind, CRef p, VRef out) const override;
  const Constraints* constraints() const override { return &constraints_; }

  // Adds a further force on single particles (see particle_force.hpp), evaluated after the
  // network's own in the order added. Its owner may change it between steps.
  void add_particle_force(std::shared_ptr<const ParticleForce> force);

  Eigen::Index particles() const { return d_.masses.size(); }
  const Vec& masses() const { return d_.masses; }
  const std::vector<NetworkSpring>& springs() const { return d_.springs; }
  const std::vector<std::string>& spring_groups() const { return d_.groups; }
  const std::vector<Eigen::Index>& pinned() const { return d_.pinned; }
  const Vec& rest_positions() const { return d_.rest_positions; }
  const Obstacle& obstacle() const { return d_.obstacle; }
  double contact_stiffness() const { return d_.contact_stiffness; }
  // The pattern every K and D of this network has.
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
  // Greedy colouring of the springs into packed_ and colour_begin_.
  void pack_springs();
  // Do anchors or contact act (the per-particle terms of the kernels)?
  bool particle_terms() const { return d_.anchor_ks != 0.0 || d_.obstacle.active(); }

  // K_ij of packed spring s for the requested kind.
  Mat3 pair_stiffness(const PackedSpring& s, CRef x, CRef v, Stiffness kind) const;
  // The diagonal block of particle p from anchors and contact; false if it is zero.
  bool particle_stiffness(Eigen::Index p, CRef x, Stiffness kind, Mat3& B) const;

  NetworkDescription d_;  // initial_positions and initial_velocities filled in
  Vec inverse_mass_;      // per DOF
  // The common mass when all particles have the same one: the kinetic energy is then
  // m |v|^2 / 2, one product of the sum of squares.
  std::optional<double> uniform_mass_;
  bool damped_ = false;                    // has a spring kd > 0
  std::vector<PackedSpring> packed_;       // in colour order
  std::vector<std::size_t> colour_begin_;  // colour c is packed_[colour_begin_[c] .. [c + 1])
  BlockPattern pattern_;
  NetworkConstraints constraints_;
  std::vector<std::shared_ptr<const ParticleForce>> particle_forces_;
};

}  // namespace odestudy
