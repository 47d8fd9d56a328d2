// Contact between the tet-mesh bodies of one spring network, as a force of the network
// (particle_force.hpp): detection (collision/detection.hpp, Teschner et al. 2003) and the
// penalty response (collision/response.hpp, naive or consistent after Heidelberger et al.
// 2004) run inside every force evaluation, at the positions the integrator asks for:
//
//   f_p += k_contact d r                 on every penetrating vertex p of a body P,
//   f_qj -= b_j k_contact d r            on the vertices of the tet of Q that contains p,
//
// so that every contact's forces sum to zero (momentum conserved) and, with b the barycentric
// coordinates of p, so do their moments.
//
// Jacobian (response.hpp's linearization: the contact as a spring to its contact point, the
// contact set, b, d, r and A frozen at the evaluation's positions):
//   df_a/dx_b = -k g_a g_b A,   g = (1, -b_0, .., -b_3) over (p, q_0, .., q_3).
// The network's K has a fixed pattern (a block per particle and two per spring); a contact
// couples particles that no spring joins, so the assembled K takes the diagonal blocks
// -k g_a^2 A alone, and the matrix-free product K p (the Krylov solvers: implicit-euler-cg,
// CVODE's GMRES) the full linearization. Both are symmetric and negative semi-definite.
//
// Potential: k max(d, 0)^2 / 2 summed over the resolved contacts at x, as for a rigid
// obstacle. The naive force is not its gradient in general (d is not a smooth function of the
// positions); the consistent one is, over each contact's lifetime (response.hpp), which the
// energy measurements show.
//
// One evaluation's contacts are kept with a copy of its positions: the Jacobian, the product
// and the potential at the same positions reuse them.
//
// History (response.hpp, "Continuity along a trajectory"): each evaluation the integrator uses
// (a force, a Jacobian or a product) commits its live contacts, which the next evaluation
// reads; observations (contacts_at, potential) read them and commit nothing. The history is
// forgotten by reset_history() (SoftBodies::initial_state() calls it: a trajectory starts there)
// and when an integrator's evaluation comes at an earlier time than the last commit (a new run
// from a state not from initial_state(), or an adaptive method retrying a rejected step). Work
// counters sum over the detections the integrator uses (for a force, a Jacobian or a product), each
// once, not those made only for an energy or a depth.
#pragma once

#include <memory>
#include <vector>

#include "odestudy/collision/detection.hpp"
#include "odestudy/collision/response.hpp"
#include "odestudy/problems/network/particle_force.hpp"

namespace odestudy {

class BodyContact final : public ParticleForce {
 public:
  struct Body {
    std::unique_ptr<TetBody> mesh;
    Eigen::Index first = 0;  // the network's particle of vertex 0
    bool self_collision = false;
  };

  BodyContact(std::vector<Body> bodies, DetectionSettings detection, ResponseSettings response);
  BodyContact(const BodyContact&) = delete;
  BodyContact& operator=(const BodyContact&) = delete;

  void add_force(double t, CRef x, CRef v, VRef f) const override;
  void add_jacobian_blocks(double t, CRef x, CRef v, Stiffness kind,
                           ParticleBlocks& blocks) const override;
  void add_stiffness_product(double t, CRef x, CRef v, Stiffness kind, CRef p,
                             VRef out) const override;
  double potential(CRef x) const override;
  bool velocity_dependent() const override { return false; }

  const std::vector<Body>& bodies() const { return bodies_; }
  // The detection and the response at positions x (not counted as work).
  const PenaltyResponse& contacts_at(CRef x) const;
  const CollisionDetector& detector() const { return detector_; }
  // Forget the contacts' history: the next evaluation starts a trajectory.
  void reset_history() const;
  // The network's particle of vertex v of body b.
  Eigen::Index particle(std::uint32_t b, std::uint32_t v) const {
    return bodies_[b].first + static_cast<Eigen::Index>(v);
  }

  // contact_evaluations, contact_candidate_pairs, contact_tests, contact_penetrating_points,
  // contact_border_points, contact_propagated_points, contact_unreached_points,
  // contact_detection_seconds, contact_response_seconds, contact_inverted_tet_points (contacts
  // in an inverted tet of Q: no force, response.hpp).
  std::vector<WorkCounter> work_counters() const;

 private:
  struct Totals {
    double evaluations = 0, candidates = 0, tests = 0, penetrating = 0, border = 0, propagated = 0,
           unreached = 0, detection_seconds = 0, response_seconds = 0;
    double inverted_tet_points = 0;
  };
  // The evaluation at x; count: one the integrator uses at time t (counted and committed).
  void update(CRef x, bool count, double t = 0.0) const;
  void accumulate() const;  // adds the evaluation at x_ to the totals

  std::vector<Body> bodies_;
  // The detection's and the response's state is scratch of the evaluation at x_.
  mutable CollisionDetector detector_;
  mutable PenaltyResponse response_;
  mutable std::vector<BodyState> states_;
  mutable std::vector<std::span<double>> forces_;
  mutable Vec x_;
  mutable bool valid_ = false;
  mutable bool counted_ = false;    // the evaluation at x_ is in the totals
  mutable bool committed_ = false;  // a commit since the last reset, at time t_committed_
  mutable double t_committed_ = 0.0;
  mutable Totals totals_;
};

}  // namespace odestudy
