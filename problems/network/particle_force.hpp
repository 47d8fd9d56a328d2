// Further forces on single particles of a spring network (problems/network/spring_network.hpp),
// added to its springs, gravity, anchors and obstacle contact:
//
//   f_p += g_p(t, x_p, v_p)   for the particles the force acts on,
//
// whose Jacobians are 3x3 blocks on the diagonal, dg_p/dx_p and dg_p/dv_p. Diagonal blocks
// are part of every network's K and D pattern, so such a force leaves the pattern (and the
// implicit solvers' maps into it) unchanged. Collision response between bodies is of this kind
// when each contact's point and normal are fixed for a step (a penalty force k d n on the
// penetrating particle, found between steps), and so is a particle held at a target.
//
// A force may also couple particles (a contact between a vertex and the tet around it): its
// Jacobian then has blocks off the diagonal, which the network's fixed pattern cannot hold.
// Such a force gives its diagonal blocks to the assembled K (add_jacobian_blocks) and its full
// Jacobian to the matrix-free product K p (add_stiffness_product), which the Krylov solvers use.
//
// The owner of a force changes its state between steps (new contacts, a moved target); the
// network only evaluates it. A force's velocity dependence must be known before an
// integrator's init(), which decides from it whether D enters the implicit solve.
#pragma once

#include <optional>

#include "odestudy/problems/problem.hpp"
#include "odestudy/problems/spring.hpp"

namespace odestudy {

// Receives the diagonal Jacobian blocks of a ParticleForce.
class ParticleBlocks {
 public:
  virtual ~ParticleBlocks() = default;
  // dg_p/dx_p of the requested Stiffness kind and dg_p/dv_p.
  virtual void add(Eigen::Index p, const Mat3& dx, const Mat3& dv) = 0;
};

class ParticleForce {
 public:
  virtual ~ParticleForce() = default;
  // f += g(t, x, v) on the particles the force acts on; x, v, f particle-major. Allocates
  // nothing.
  virtual void add_force(double t, CRef x, CRef v, VRef f) const = 0;
  // blocks.add(p, dg_p/dx_p, dg_p/dv_p) for every particle the force acts on.
  virtual void add_jacobian_blocks(double t, CRef x, CRef v, Stiffness kind,
                                   ParticleBlocks& blocks) const = 0;
  // out += (dg/dx) p of the requested Stiffness kind. The default: the diagonal blocks of
  // add_jacobian_blocks applied to p; a force that couples particles overrides it.
  virtual void add_stiffness_product(double t, CRef x, CRef v, Stiffness kind, CRef p,
                                     VRef out) const;
  // The potential whose negative gradient the force is (0 for a force without one), a term of
  // the network's energy.
  virtual double potential(CRef x) const = 0;
  // Is g = -grad potential + D v with D = dg/dv symmetric and independent of v and t (what
  // MechanicalSystem::potential() requires)? False unless a force says so.
  virtual bool gradient_of_potential() const { return false; }
  // Does g depend on v?
  virtual bool velocity_dependent() const = 0;
};

// The diagonal blocks' share of K p: out_q += dg_q/dx_q p_q.
class DiagonalProduct final : public ParticleBlocks {
 public:
  DiagonalProduct(CRef p, VRef out) : p_(p), out_(out) {}
  void add(Eigen::Index q, const Mat3& dx, const Mat3& /*dv*/) override {
    out_.segment<3>(3 * q) += dx * p_.segment<3>(3 * q);
  }

 private:
  CRef p_;
  VRef out_;
};

inline void ParticleForce::add_stiffness_product(double t, CRef x, CRef v, Stiffness kind, CRef p,
                                                 VRef out) const {
  DiagonalProduct blocks(p, out);
  add_jacobian_blocks(t, x, v, kind, blocks);
}

// A zero-length spring with damper from one particle to a target point, for holding a
// particle where a user drags it:
//
//   g_p = -ks (x_p - target) - kd v_p,   potential ks |x_p - target|^2 / 2,
//   dg_p/dx_p = -ks I,   dg_p/dv_p = -kd I.
//
// Inactive (no force) until hold() names a particle (an index of the network it is added to);
// hold() again moves the target or takes another particle.
class TargetSpring final : public ParticleForce {
 public:
  TargetSpring(double ks, double kd) : ks_(ks), kd_(kd) {}

  void hold(Eigen::Index particle, const Vec3& target) {
    particle_ = particle;
    target_ = target;
  }
  void release() { particle_.reset(); }
  const std::optional<Eigen::Index>& particle() const { return particle_; }
  const Vec3& target() const { return target_; }

  void add_force(double /*t*/, CRef x, CRef v, VRef f) const override {
    if (!particle_) return;
    const Eigen::Index p = *particle_;
    f.segment<3>(3 * p) -= ks_ * (x.segment<3>(3 * p) - target_) + kd_ * v.segment<3>(3 * p);
  }
  void add_jacobian_blocks(double /*t*/, CRef /*x*/, CRef /*v*/, Stiffness /*kind*/,
                           ParticleBlocks& blocks) const override {
    if (particle_) blocks.add(*particle_, -ks_ * Mat3::Identity(), -kd_ * Mat3::Identity());
  }
  double potential(CRef x) const override {
    if (!particle_) return 0.0;
    return 0.5 * ks_ * (x.segment<3>(3 * *particle_) - target_).squaredNorm();
  }
  bool gradient_of_potential() const override { return true; }
  bool velocity_dependent() const override { return kd_ > 0.0; }

 private:
  double ks_ = 0.0;
  double kd_ = 0.0;
  std::optional<Eigen::Index> particle_;
  Vec3 target_ = Vec3::Zero();
};

}  // namespace odestudy
