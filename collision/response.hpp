// Collision response: a penalty force on every penetrating point (lecture, "Kollisionsantwort":
// given two colliding tet meshes P and Q, which restoring force?), from its penetration depth
// d and direction r:
//
//   F_p = k_contact max(d, 0) r       on the penetrating vertex p of P,
//   F_j = -b_j F_p                    on the vertices q_j of the tet of Q that contains p,
//
// b the barycentric coordinates of p in that tet (sum b_j = 1), so that the forces of a
// contact sum to zero (linear momentum is conserved) and, since p = sum b_j q_j, their
// moments too (p x F_p - sum b_j q_j x F_p = 0).
//
// Naive ("naiver Ansatz"): d and r from the closest point c of Q's surface to p: d = |c - p|,
// r = (c - p) / d. Near the midplane of a thin part of Q the closest surface switches sides
// and the force flips: implausible forces, and points pushed through ("Durchtunneln").
//
// Consistent (B. Heidelberger, M. Teschner, R. Keiser, M. Müller, M. Gross, "Consistent
// penetration depth estimation for deformable collision response", VMV 2004; the notes'
// "Konsistente Penalty Forces"), per pair (P, Q):
//   1. the penetrating points of P (the detection's point contacts);
//   2. the intersecting edges of P, from a penetrating point p to a free point, and the
//      point x_i where each crosses Q's surface first (nearest to p; the crossing is decided
//      exactly, narrow_phase.hpp), with the normal n_i there interpolated from Q's vertex
//      normals by the crossing's barycentric coordinates in its surface triangle;
//   3. border points (penetrating points on an intersecting edge):
//        d(p) = sum w_i (x_i - p) . n_i / sum w_i,   r(p) = sum w_i n_i / |sum w_i n_i|,
//        w_i = 1 / |x_i - p|^2;
//   4. propagation, breadth first through P's edges among its penetrating points, one layer
//      at a time: a point p of layer k + 1 takes its neighbours p_i of layers <= k,
//        d(p) = sum mu_i ((p_i - p) . r_i + d(p_i)) / sum mu_i,
//        r(p) = sum mu_i r_i / |sum mu_i r_i|,   mu_i = 1 / |p_i - p|^2
//      (the same inverse-square weight as in phase 3; the paper leaves mu open). A layer uses
//      only earlier layers, so the result does not depend on the order within a layer.
// Points with no path of penetrating points to a border point (P wholly inside Q) are
// counted as unreached and get no force: their depth is unknown, and none is invented.
// A point in an inverted tet of Q is not inside Q: an inverted tet covers its region with the
// negative orientation (it adds -1 to the winding number of Q's surface there). Where it is the
// only tet (a sliver on a coarse surface crushed through, as the --quick pair makes them), or
// where it overlaps a positive one (Q folded, as the U's arms make them on impact), Q's surface
// is folded over the point and the point is outside Q's volume. The consistent method takes a
// point as inside only where the signed count of Q's tets containing it (the detector's
// `winding`: +1 a positive tet, -1 an inverted one, orient3d exact) is >= 1; the naive one, as
// before, where the tet the detector reports (the smallest index) is positive. Such a contact
// is counted (inverted_tet_points), gets no force, and is a free point for the consistent
// method's edges: otherwise its edges' crossings with the folded surface, far along nearly
// tangent edges, give it a depth of centimetres a millimetre from the surface, switched on in
// one step when the point enters the fold (on the --quick U, 4.5 times the impact energy in one
// step). The naive depth there is the distance to Q's surface, small and continuous, and the
// naive method keeps its rule (its measured tunnelling on the slab is of that rule). A point
// exactly on
// Q's surface (x_i = p) has d = 0 and r = n_i. A direction that cancels (sum w n = 0) leaves the
// point to the propagation, or unreached. On a planar contact every x_i and n_i lie on the plane,
// so phase 3 gives each border point its distance to the plane and phase 4 carries it exactly: (p_i
// - p) . n + d(p_i) is p's own distance. The depth is exact there up to round-off.
//
// Lifetime of a consistent contact (continuity along a trajectory). The consistent depth is not
// continuous in the positions: a point that becomes resolved (a border path appears), that
// enters Q where the crossings near it are excluded (self-contact: a point passing from its own
// one-ring's tets into the next), or whose border crossings or propagation sources change (an
// edge's free end enters Q), gets centimetres of depth in one step; a force switched on, or
// stepped up, by k d0 in one step does work of order k d0^2 / 2 that the way out does not take
// back, whatever the step (on the --quick U, up to 34 times the impact energy in one step). So
// the consistent response keeps each contact (P, Q, vertex) over its lifetime, as a spring to
// its contact point (the linearization below, now the force itself):
//   - it begins when the point is resolved and has no live contact: r = the method's r(p),
//     the reaction's tet T and weights b0 = p's tet and barycentric coordinates there, and
//     d0 = 0 (its force starts at zero; a point entering through Q's surface is O(v h) deep
//     there) except on the first evaluation of a trajectory, where d0 = the method's depth (a
//     state that starts in contact, the pressed block, has the method's own depth);
//   - while it lives, d = d0 + r . (sum_j b0_j q_j - p): the depth along the stored direction
//     of the contact point that moves with T, with F_p = k max(d, 0) r and -b0_j F_p on T's
//     vertices, the gradient of k max(d, 0)^2 / 2: a conservative force, so that velocity
//     Verlet's energy error over a contact goes to 0 with h;
//   - it ends when d <= 0 (no force; the point, if still resolved, begins anew), also after
//     its point has left Q (no longer detected, or winding <= 0): such a contact is appended
//     to the detector's, so that every force ends at zero.
// Linear momentum is conserved (sum b0_j = 1); angular momentum only while p = sum b0_j q_j (at
// the contact's beginning): its torque is (p - sum b0_j q_j) x F_p. A point unreached by the
// propagation keeps its live contact. The contacts are read by every compute() and replaced
// by commit() (the evaluations an integrator uses; an observation at other positions reads
// them and leaves them); reset_history() starts a trajectory. The naive method has no memory.
//
// Self-contact (P = Q, when the body tests itself): the same, except that surface triangles
// incident to the edge's endpoints (with SelfSkip::one_ring: with a vertex in their one-ring)
// are not crossings, and for the naive method not candidates for the closest point.
//
// Linearization for implicit methods: the contact as a spring to its contact point,
//   E = k/2 (a - p)^T A (a - p),   a = p0 + d r + sum_j b_j (q_j - q_j0)   (b, d, r, A frozen),
// the contact point moving with Q's tet. At the current positions its forces are F_p and F_j
// above. With the vertices (p, q_0, .., q_3) and g = (1, -b_0, .., -b_3), its Jacobian is
//   df_a/dx_b = -k g_a g_b A,
// symmetric and negative semi-definite, with rows summing to zero (it conserves momentum for
// any displacement). A is the derivative of the closest-point offset: the consistent method
// takes A = r r^T (exact for a planar contact, where d(p) is the distance to the plane); the
// naive one the projector of the closest feature: n n^T on a face, I - t t^T on an edge of
// direction t, I at a vertex (exact away from feature switches). What it drops: the change
// of b_j with p in the reactions (-F_p (grad b_j)^T) and of the surface with Q's other
// vertices. The per-point 3x3 block for a core that takes only those is df_p/dp = -k A.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "odestudy/collision/detection.hpp"

namespace odestudy {

using Mat3 = Eigen::Matrix3d;

enum class ResponseMethod { naive, consistent };

struct ResponseSettings {
  ResponseMethod method = ResponseMethod::consistent;
  double k_contact = 1e3;  // penalty stiffness [N/m]
};

// One penetrating point p of body P in body Q and its penalty force.
struct ContactForce {
  std::uint32_t body_p = 0, vertex = 0;         // p
  std::uint32_t body_q = 0, tet = 0;            // the tet of Q containing p (consistent: T)
  std::array<std::uint32_t, 4> tet_vertices{};  // its vertices q_j
  std::array<double, 4> weights{};              // b: p's barycentric coordinates (b0)
  bool resolved = false;                        // false: no depth (unreached), no force
  bool inverted = false;          // winding <= 0 (in an inverted tet of Q): not inside Q, no force
  bool border = false;            // consistent: a border point (phase 3)
  double depth = 0.0;             // d
  Vec3 direction = Vec3::Zero();  // r (unit): the force's direction on p
  Vec3 force = Vec3::Zero();      // F_p = k max(d, 0) r; -b_j F_p on Q's vertex j
  Mat3 projector = Mat3::Zero();  // A of the linearization
};

// The five vertices of a contact's linearization and its blocks df_a/dx_b = -g_a g_b k A.
struct ContactLinearization {
  std::array<std::uint32_t, 5> body{};
  std::array<std::uint32_t, 5> vertex{};
  std::array<double, 5> g{};
  Mat3 k_projector = Mat3::Zero();  // k A (zero for an unresolved contact)
  Mat3 block(int a, int b) const { return -g[a] * g[b] * k_projector; }
};

struct ResponseCounters {
  std::size_t penetrating_points = 0;      // contacts answered (phase 1)
  std::size_t intersecting_edges = 0;      // consistent: edges from a penetrating to a free point
  std::size_t edges_without_crossing = 0;  // of those, edges whose crossing was not found
  std::size_t border_points = 0;           // consistent: points with a depth from phase 3
  std::size_t propagated_points = 0;       // consistent: points with a depth from phase 4
  std::size_t unreached_points = 0;        // points left without depth (no force)
  std::size_t inverted_tet_points = 0;     // contacts in an inverted tet of Q (no force)
  double max_depth = 0.0;                  // the deepest resolved penetration
  double seconds = 0.0;                    // wall time of compute()
};

class PenaltyResponse {
 public:
  explicit PenaltyResponse(ResponseSettings settings = {});
  const ResponseSettings& settings() const { return settings_; }

  // The forces of the detector's point contacts at the bodies' current positions (the same
  // bodies, in the same order, as given to its last detect()).
  void compute(std::span<const BodyState> bodies, const CollisionDetector& detector);

  // In the order of the detector's point contacts, then (consistent) the live contacts whose
  // point the detector no longer reports inside Q.
  const std::vector<ContactForce>& contacts() const { return contacts_; }
  const ResponseCounters& counters() const { return counters_; }

  // The live contacts of the last compute() become those the next compute() reads.
  void commit();
  // Forget the live contacts: the next compute() starts a trajectory (d0 = the method's d).
  void reset_history();

  // forces[b] (3 per vertex of body b) += the contact forces on body b's vertices.
  void add_forces(std::span<const std::span<double>> forces) const;
  ContactLinearization linearization(const ContactForce& c) const;

 private:
  struct Edge {
    std::uint32_t contact;  // index of the penetrating end's contact
    std::uint32_t free;     // the free end (a vertex of P)
  };
  struct BodyScratch {
    std::vector<std::uint32_t> mark;          // == stamp: penetrating in the current pair
    std::vector<std::uint32_t> slot;          // its contact index
    std::vector<std::uint32_t> normal_stamp;  // == stamp: normal computed this call
    std::vector<Vec3> normal;
  };
  void consistent_pair(std::span<const BodyState> bodies, std::size_t begin, std::size_t end,
                       SelfSkip skip);
  void naive_pair(std::span<const BodyState> bodies, std::size_t begin, std::size_t end,
                  SelfSkip skip);
  const Vec3& normal_of(const BodyState& q, std::uint32_t body, std::uint32_t v);
  void insert_surface(const BodyState& q, const Aabb* region);

  struct Live {  // a consistent contact over its lifetime
    std::uint32_t body_p, body_q, vertex, tet;
    std::array<std::uint32_t, 4> tet_vertices;
    std::array<double, 4> weights;  // b0
    Vec3 direction;                 // r
    double depth0;                  // d0
  };
  void apply_lifetimes(std::span<const BodyState> bodies);

  ResponseSettings settings_;
  std::vector<ContactForce> contacts_;
  std::vector<Live> live_;               // sorted by (body_p, body_q, vertex), as the contacts
  std::vector<double> depth0_;           // per contact of the last compute(): its d0
  std::vector<std::uint8_t> live_seen_;  // per live contact: its point was detected
  bool fresh_ = true;                    // no commit since construction or reset_history()
  ResponseCounters counters_;
  std::vector<BodyScratch> scratch_;
  std::uint32_t pair_stamp_ = 0, call_stamp_ = 0;
  BoxHash triangles_;
  std::vector<std::uint32_t> triangle_visit_;  // closest-point search: == search stamp: visited
  std::uint32_t search_stamp_ = 0;
  std::vector<Edge> edges_;
  // Per contact of the current pair (indexed by contact - begin): phase 3's sums.
  std::vector<double> sum_w_, sum_wd_;
  std::vector<Vec3> sum_wn_;
  std::vector<std::uint8_t> on_surface_;
  std::vector<std::uint32_t> layer_, next_layer_;
  std::vector<std::uint32_t> queued_;  // per contact of the pair: == layer stamp: queued
  std::vector<std::uint8_t> assigned_;
};

}  // namespace odestudy
