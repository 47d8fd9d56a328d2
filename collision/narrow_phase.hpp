// The narrow phase: exact tests on closed tets, triangles and segments, decided by the exact
// orientation predicates (predicates.hpp), so that touching counts as intersecting (closed
// sets, as CGAL's do_intersect) and every answer is the one of real arithmetic.
//
// Vertex in tet (Teschner et al. 2003): the barycentric coordinates of p in the tet
// (v0, v1, v2, v3) are b_i = V_i / V, V = orient3d(v0, v1, v2, v3) and V_i the same with p in
// place of v_i; p is in the closed tet when every b_i >= 0, i.e. when each V_i has the sign of
// V or is zero. The signs are exact; the weights are the floating-point V_i (clamped at zero
// where the exact sign is zero) divided by their sum, so they are >= 0 and sum to 1 within
// round-off. A tet of either orientation works (a deformed tet may invert); a tet of zero
// volume has no interior and contains no point for this test.
//
// Tet-tet ("exakter Schnitttest zwischen 2 Tetraedern" in the notes), for two tets of nonzero
// volume A and B: they intersect if and only if
//   (1) no face plane of either separates them (the other's four vertices strictly outside),
//   and (2) a vertex of one lies in the other, or an edge of one meets a face of the other
//   transversally (its endpoints not both in the face's plane).
// Why this is exact on every configuration: A and B are closed convex polytopes, so if they
// intersect, a vertex of A n B lies on faces of both; it is then a vertex of one inside the
// other, or a point where an edge of one meets a (closed) face of the other. An edge lying in
// a face's plane that meets the face either has an endpoint in it (a vertex inside, case 2),
// or crosses one of the face's edges, where it meets the neighbouring face transversally, or
// runs along that edge's line over both its ends (vertices of the other inside). Every test
// is a sign of orient3d, 16 + 16 face signs and at most 36 edge-edge signs orient3d(a_i, a_k,
// b_m, b_n), each computed once. This is the separating-axis test (face normals and edge
// cross products) in the form of orientations: no axis is ever constructed.
// A tet of zero volume is the union of its four (possibly degenerate) triangles; pairs with
// one are answered by the general triangle tests below.
//
// Segment-triangle (closed, any degeneracy): by orient3d when the segment meets the plane in
// one point, in the plane (exact orient2d on the coordinate projection that keeps the
// triangle non-degenerate) when it lies in it, and as three segment-segment tests when the
// triangle is degenerate.
#pragma once

#include <array>

#include "odestudy/collision/tet_body.hpp"

namespace odestudy {

using Tet = std::array<Vec3, 4>;

// Whether p lies in the closed tet t; when it does and `weights` is given, its barycentric
// coordinates there.
bool point_in_tet(const Vec3& p, const Tet& t, std::array<double, 4>* weights = nullptr);

// Whether the closed tets a and b intersect (exact): the plain form, every face sign by
// orient3d (the reference for tets_intersect_exact, and the test of tets of zero volume).
bool tets_intersect(const Tet& a, const Tet& b);

// The per-tet data of the tet-tet test, computed once a tet (tet_shape), not once a pair:
// the exact orientation sign, the tet positively oriented (v2 and v3 swapped when it is
// inverted), its four outward face normals n_j = (x_k - x_i) x (x_l - x_i) for face j =
// (i, k, l) = kFace[j] (narrow_phase.cpp) in floating point, and for each face the
// componentwise max(|x_k - x_i|, |x_l - x_i|).
//
// The separating-plane filter before the exact tet-tet test (for the broad phase's pairs,
// most of which are disjoint): the interval [lo_j, hi_j] of the tet's own vertices' fl(n_j .
// x). Two tets are disjoint if along some n_j their intervals are apart by more than the
// rounding of the dot products: |fl(n . x) - n . x| <= gamma_3 sum_i |n_i| |x_i| <= gamma_3
// |n|_1 M (gamma_3 = 3 eps / (1 - 3 eps), M the largest |coordinate|; Higham, "Accuracy and
// Stability of Numerical Algorithms", 3.1), so with E = 4e-16 |n|_1 (M_a + M_b) + 2^-1000
// (the constant for products that underflow, the factor for the rounding of E and of the gap)
// a gap > E means a plane n . x = c strictly between the tets, whatever n's own rounding
// error: n need not be the exact normal, any direction separates. The filter never rejects
// an intersecting pair; it rejects most disjoint ones (those separated by a face plane with a
// gap above round-off), and the rest go to the exact test. Used only when every |coordinate|
// <= 2^250 (no product overflows); otherwise, or for NaN, it decides nothing.
//
// The exact test on this data (tets_intersect_exact): the face signs side[j][i] =
// orient3d(face j of B, a_i) = det[x_k - x_i, x_l - x_i, a_i - x_i] are evaluated as
// n_j . (a_i - x_i) with the stored n_j, 3 products and 2 sums a sign instead of orient3d's 9
// differences, 9 products and 5 sums. Why orient3d's semi-static bound still holds: with u,
// v, w the rounded differences x_k - x_i, x_l - x_i, a_i - x_i, the value is
// fl(fl(n_x w_x + n_y w_y) + n_z w_z), n_x = fl(fl(u_y v_z) - fl(u_z v_y)) and so on: the same
// operation tree as orient3d_signed's (a difference times a 2x2 minor of two other
// differences, three such terms summed), a different permutation of the triple product. Each
// of its six products U_a V_b W_c carries 7 roundings (three differences, the product of two,
// the minor's subtraction, the product with w, the first sum; the last sum rounds the whole
// value by one factor 1 + delta, which keeps its sign), so before that last rounding the
// value is within gamma_7 sum |U_a V_b W_c| of the exact determinant. Each product has one
// factor from each axis (u_y v_z w_x, ...), so that sum is <= 6 mx my mz / (1 - eps)^3 with
// m_k the largest rounded |difference| along axis k over u, v and w (the stored face maxima
// and |w|). A computed |value| > fl(5e-15 mx my mz) therefore has the exact sign: 5e-15 >=
// 6 gamma_7 (1 + eps) / (1 - eps)^6 (static_assert in narrow_phase.cpp; 4.67e-15), the slack
// covering the roundings of the bound itself and of the last sum. Conditions, as for
// orient3d: every m_k in [2^-300, 2^300], so that nothing overflows and a product that
// underflows errs by at most 2^-1075 (times a further factor <= m_k if it is one of the
// minor's), below 2^-120 of the bound >= 2^-948 in all, inside the slack; a zero m_k makes the
// determinant exactly zero (a rounded difference is zero only if the coordinates are equal).
// Otherwise, or when the bound does not certify the sign, the exact orient3d (expansions, big
// integers) decides. narrow_phase.cpp is compiled with -ffp-contract=off, so no multiply-add fusion
// changes that operation tree.
struct TetShape {
  Tet x;                          // positively oriented when orientation != 0
  int orientation = 0;            // the exact sign of orient3d(t) of the tet as given
  std::array<Vec3, 4> normal;     // outward (for orientation != 0) face normals n_j
  std::array<Vec3, 4> face_span;  // max(|x_k - x_i|, |x_l - x_i|) per axis, face j
  std::array<double, 4> lo, hi;   // the tet's own extent along normal j
  std::array<double, 4> norm1;    // |normal_j|_1
  double magnitude = 0.0;         // max |coordinate| of x; NaN or > 2^250: no filter
};
TetShape tet_shape(const Tet& t);

// True only if the closed tets are disjoint (certified, see TetShape); false: undecided.
bool tets_separated(const TetShape& a, const TetShape& b);

// What tets_intersect_exact did, for tests: face signs the bound did not certify.
struct TetTestStats {
  long face_sign_fallbacks = 0;
};

// Whether the closed tets intersect (exact), from the per-tet data: the face signs as above,
// a vertex of one inside all four faces of the other returns true and a face with all four
// of the other's vertices strictly outside false, as soon as either is known; then the edge
// stage of tets_intersect(Tet, Tet). Tets of zero volume go to tets_intersect(Tet, Tet).
bool tets_intersect_exact(const TetShape& a, const TetShape& b, TetTestStats* stats = nullptr);

// The same, the separating-plane filter first.
inline bool tets_intersect(const TetShape& a, const TetShape& b) {
  return !tets_separated(a, b) && tets_intersect_exact(a, b);
}

// Whether the closed segment pq and the closed triangle (t0, t1, t2) intersect (exact).
bool segment_intersects_triangle(const Vec3& p, const Vec3& q, const Vec3& t0, const Vec3& t1,
                                 const Vec3& t2);

// Whether the closed segments pq and ab intersect (exact).
bool segments_intersect(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b);

// Where the segment from p to q crosses the triangle (t0, t1, t2), when it meets the
// triangle's plane in one point inside the closed triangle: x = p + t (q - p) and the
// barycentric coordinates lambda of x in the triangle (x = sum lambda_k t_k). The decision is
// exact; t and lambda are floating point (from the same orientations: t = o_p / (o_p - o_q)
// with o = orient3d(t0, t1, t2, .), lambda_k proportional to orient3d(p, q, t_k+1, t_k+2)).
struct SegmentCrossing {
  double t = 0.0;
  std::array<double, 3> lambda{};
};
bool segment_crosses_triangle(const Vec3& p, const Vec3& q, const Vec3& t0, const Vec3& t1,
                              const Vec3& t2, SegmentCrossing& crossing);

}  // namespace odestudy
