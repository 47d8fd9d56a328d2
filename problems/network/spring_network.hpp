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
// The kernels (force, K and D assembly, matrix-free K p) visit the springs in the
// description's order (the mesh order: on the cloth, neighbours in the grid are neighbours in
// the list), stored for them as structure-of-arrays (32-bit endpoints, k, kd, l0), each spring's
// quantities computed once from one square root and one division (r = d / L as d * (1 / L)).
// The per-spring arithmetic (spring_kernels.hpp) runs several springs per register: two with
// SSE2, four with AVX2 where the processor has it (chosen at run time, bitwise the same
// results). On one thread the force and the product add each spring's result to its two
// particles straight from the registers, spring after spring; on more threads (above a size
// threshold) every spring's result is written per spring, in chunks of 64, and every particle
// sums those of its incident springs in increasing spring order (owner computes). The assembly
// always runs owner-computes by block columns (the storage order of K and D): every spring's
// blocks are computed once (64 springs at a time, several per register, in the order in which
// the particles first need them, into a ring of the chunks still to be read: 295 kB on the
// n = 128 cloth), and particle p writes its springs' blocks into its three columns in row order
// and its diagonal block once, so K and D are written front to back without zeroing first.
// Either way every particle receives the same contributions in the same order, so the results
// are bitwise identical on any number of threads (given the same per-spring arithmetic in every
// loop: no FMA contraction, which the kernels' files are compiled without). One thread runs the
// kernels of one network at a time: the per-spring buffers are the network's own. Particle
// forces are evaluated after the kernels, on one thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "odestudy/problems/network/block_pattern.hpp"
#include "odestudy/problems/network/network_constraints.hpp"
#include "odestudy/problems/network/obstacle.hpp"
#include "odestudy/problems/network/parallel.hpp"
#include "odestudy/problems/network/particle_force.hpp"
#include "odestudy/problems/network/spring_kernels.hpp"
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
  // Springs + anchors + gravity + contact + the particle forces' potentials, the potential
  // part of energy(); nullopt when a particle force is not the gradient of its potential.
  std::optional<double> potential(CRef x) const override;
  const Constraints* constraints() const override { return &constraints_; }

  // Adds a further force on single particles (see particle_force.hpp), evaluated after the
  // network's own in the order added. Its owner may change it between steps.
  void add_particle_force(std::shared_ptr<const ParticleForce> force);

  Eigen::Index particles() const { return d_.masses.size(); }
  const Vec& masses() const { return d_.masses; }
  double gravity() const { return d_.g; }
  const std::vector<NetworkSpring>& springs() const { return d_.springs; }
  const std::vector<std::string>& spring_groups() const { return d_.groups; }
  const std::vector<Eigen::Index>& pinned() const { return d_.pinned; }
  const Vec& rest_positions() const { return d_.rest_positions; }
  const Obstacle& obstacle() const { return d_.obstacle; }
  double contact_stiffness() const { return d_.contact_stiffness; }
  // The pattern every K and D of this network has.
  const SpMat& stiffness_pattern() const { return pattern_.pattern(); }

 protected:
  void eval_force(double t, CRef x, CRef v, VRef f) const override;
  void eval_force_jacobians(double t, CRef x, CRef v, SpMat* K, SpMat* D,
                            Stiffness kind) const override;

 private:
  // The springs as the kernels read them, in list order; k = ks / s of the law.
  struct KernelSprings {
    std::vector<std::int32_t> i, j;
    std::vector<double> k, kd, l0;
  };
  // compute(begin, end, out) writes springs [begin, end)'s 3 numbers each (a stride of
  // kResult, spring_kernels.hpp); accumulate(begin, end) adds each of them to its particles in
  // spring order; apply(p, s, in, j_side) adds spring s's to particle p (j_side: p is its j).
  // On one thread accumulate() over all springs, on more compute() of all springs into
  // scratch_ and then every particle's apply() over its incident springs in order (see the
  // header comment).
  template <class Compute, class Accumulate, class Apply>
  void for_each_spring(const Compute& compute, const Accumulate& accumulate,
                       const Apply& apply) const;
  // body(p) for every particle p, split between threads.
  template <class Body>
  void for_each_particle(const Body& body) const;
  // body(p0, p1, part) for consecutive ranges of particles [p0, p1) covering all, one a thread,
  // each with its own `scratch_size` doubles of `scratch` at `part`.
  template <class Body>
  void for_each_particle_range(std::size_t scratch_size, std::vector<double>& scratch,
                               const Body& body) const;
  // kernel_springs_ as the chunk kernels read them.
  spring_kernels::Springs kernel_spring_arrays() const;
  // Will the kernels run on more than one thread?
  bool parallel() const;
  // The kernels' spring arrays and each particle's incident springs.
  void pack_springs();
  // The assembly's block order and ring (block_springs_ .. block_slots_).
  void order_blocks();
  // Do anchors or contact act (the per-particle terms of the kernels)?
  bool particle_terms() const { return d_.anchor_ks != 0.0 || d_.obstacle.active(); }

  // potential() without the check of the particle forces.
  double potential_energy(CRef x) const;

  // The diagonal block of particle p from anchors and contact; false if it is zero.
  bool particle_stiffness(Eigen::Index p, CRef x, Stiffness kind, Mat3& B) const;

  NetworkDescription d_;  // initial_positions and initial_velocities filled in
  Vec inverse_mass_;      // per DOF
  // The common mass when all particles have the same one: the kinetic energy is then
  // m |v|^2 / 2, one product of the sum of squares.
  std::optional<double> uniform_mass_;
  bool damped_ = false;  // has a spring kd > 0
  KernelSprings kernel_springs_;
  // Particle p's springs are incident_[incident_begin_[p] .. [p + 1]), in increasing order,
  // each as 2 s + (p is its j).
  std::vector<std::size_t> incident_begin_;
  std::vector<std::uint32_t> incident_;
  // kResult per spring (spring_kernels.hpp): the parallel force and product.
  mutable std::vector<double> scratch_;
  // The assembly computes each spring's blocks once, in chunks of kChunk springs in block order
  // (by min(i, j), then by index: the order in which the particles first read them), into a
  // ring of block_slots_ chunks (a power of 2) per range of particles, blocks_. block_springs_
  // is kernel_springs_ in block order, block_position_[s] spring s's place in it; particle p
  // reads the blocks at places < block_need_[p] (increasing in p), a range from p0 none below
  // block_start_[p0].
  KernelSprings block_springs_;
  std::vector<std::uint32_t> block_position_;
  std::vector<std::uint32_t> block_need_;
  std::vector<std::uint32_t> block_start_;
  std::size_t block_slots_ = 1;
  mutable std::vector<double> blocks_;
  BlockPattern pattern_;
  NetworkConstraints constraints_;
  std::vector<std::shared_ptr<const ParticleForce>> particle_forces_;
};

}  // namespace odestudy
