#include "odestudy/collision/narrow_phase.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "odestudy/collision/predicates.hpp"

namespace odestudy {

namespace {

// The outward faces of a positively oriented tet: face j is opposite vertex j (see tet_body.cpp).
constexpr int kFace[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
// The six edges (i < k) and the index of each ordered pair.
constexpr int kEdge[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
constexpr int kEdgeIndex[4][4] = {{-1, 0, 1, 2}, {0, -1, 3, 4}, {1, 3, -1, 5}, {2, 4, 5, -1}};

int orientation(const Tet& t) {
  return orient3d(t[0], t[1], t[2], t[3]);
}

// The same tet with positive orientation (v2 and v3 swapped when it is inverted).
Tet positively_oriented(const Tet& t, int sign) {
  if (sign > 0) return t;
  return {t[0], t[1], t[3], t[2]};
}

// ---- coplanar and degenerate configurations -------------------------------------------------

// A coordinate to drop so that the projection of the triangle on the other two is
// non-degenerate (exactly), or -1 when the three points are collinear.
int drop_axis(const Vec3& a, const Vec3& b, const Vec3& c) {
  for (int k : {2, 0, 1}) {
    const int i = (k + 1) % 3, j = (k + 2) % 3;
    if (orient2d(a, b, c, i, j) != 0) return k;
  }
  return -1;
}

// Closed segments pq and ab in the projection on coordinates (i, j).
bool segments_intersect_2d(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b, int i,
                           int j) {
  const int o1 = orient2d(p, q, a, i, j), o2 = orient2d(p, q, b, i, j);
  const int o3 = orient2d(a, b, p, i, j), o4 = orient2d(a, b, q, i, j);
  if (o1 * o2 > 0 || o3 * o4 > 0) return false;
  if (o1 == 0 && o2 == 0 && o3 == 0 && o4 == 0) {
    // Collinear: the segments overlap when their extents overlap on both coordinates.
    for (int c : {i, j}) {
      if (std::max(p[c], q[c]) < std::min(a[c], b[c]) ||
          std::max(a[c], b[c]) < std::min(p[c], q[c])) {
        return false;
      }
    }
  }
  return true;
}

// Closed segment pq and closed non-degenerate triangle, all in one plane, projected on (i, j).
bool segment_triangle_2d(const Vec3& p, const Vec3& q, const Vec3& t0, const Vec3& t1,
                         const Vec3& t2, int i, int j) {
  const int s = orient2d(t0, t1, t2, i, j);
  const auto inside = [&](const Vec3& x) {
    return s * orient2d(t0, t1, x, i, j) >= 0 && s * orient2d(t1, t2, x, i, j) >= 0 &&
           s * orient2d(t2, t0, x, i, j) >= 0;
  };
  return inside(p) || inside(q) || segments_intersect_2d(p, q, t0, t1, i, j) ||
         segments_intersect_2d(p, q, t1, t2, i, j) || segments_intersect_2d(p, q, t2, t0, i, j);
}

// The three triangles' edges and the tet's: a closed triangle against a closed tet of nonzero
// volume. They intersect iff a vertex of the triangle is in the tet, an edge of the triangle
// meets a face of the tet, or an edge of the tet meets the triangle (the vertices of their
// intersection polygon are of one of these kinds).
bool triangle_intersects_tet(const Vec3& t0, const Vec3& t1, const Vec3& t2, const Tet& b) {
  const std::array<const Vec3*, 3> tri = {&t0, &t1, &t2};
  for (const Vec3* v : tri) {
    if (point_in_tet(*v, b)) return true;
  }
  const Tet pb = positively_oriented(b, orientation(b));
  for (int e = 0; e < 3; ++e) {
    const Vec3& p = *tri[e];
    const Vec3& q = *tri[(e + 1) % 3];
    for (const auto& f : kFace) {
      if (segment_intersects_triangle(p, q, pb[f[0]], pb[f[1]], pb[f[2]])) return true;
    }
  }
  for (const auto& e : kEdge) {
    if (segment_intersects_triangle(b[e[0]], b[e[1]], t0, t1, t2)) return true;
  }
  return false;
}

// Two closed triangles (possibly degenerate) meet iff an edge of one meets the other.
bool triangles_intersect(const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& b0,
                         const Vec3& b1, const Vec3& b2) {
  return segment_intersects_triangle(a0, a1, b0, b1, b2) ||
         segment_intersects_triangle(a1, a2, b0, b1, b2) ||
         segment_intersects_triangle(a2, a0, b0, b1, b2) ||
         segment_intersects_triangle(b0, b1, a0, a1, a2) ||
         segment_intersects_triangle(b1, b2, a0, a1, a2) ||
         segment_intersects_triangle(b2, b0, a0, a1, a2);
}

// Tets of which at least one has zero volume: a flat tet is the union of its four triangles.
bool tets_intersect_degenerate(const Tet& a, int sa, const Tet& b, int sb) {
  if (sa != 0) return tets_intersect_degenerate(b, sb, a, sa);
  for (const auto& fa : kFace) {
    if (sb != 0) {
      if (triangle_intersects_tet(a[fa[0]], a[fa[1]], a[fa[2]], b)) return true;
      continue;
    }
    for (const auto& fb : kFace) {
      if (triangles_intersect(a[fa[0]], a[fa[1]], a[fa[2]], b[fb[0]], b[fb[1]], b[fb[2]])) {
        return true;
      }
    }
  }
  return false;
}

// side[j][i] = orient3d(face j of one tet, vertex i of the other), both positively oriented:
// < 0 on the tet's side of the face's plane, > 0 outside.
using SideSigns = std::array<std::array<int, 4>, 4>;

// Face j's plane separates the tets: all four of the other's vertices strictly outside.
bool separating_face(const SideSigns& side, int j) {
  return side[j][0] > 0 && side[j][1] > 0 && side[j][2] > 0 && side[j][3] > 0;
}

// Vertex i of the other tet is in this one: on the inner side of (or on) all four planes.
bool vertex_inside(const SideSigns& side, int i) {
  return side[0][i] <= 0 && side[1][i] <= 0 && side[2][i] <= 0 && side[3][i] <= 0;
}

// The edge stage of the tet-tet test (narrow_phase.hpp), for positively oriented tets a and b
// of nonzero volume with no separating face and no vertex of one in the other: whether an
// edge of one meets a face of the other transversally.
bool edges_meet_faces(const Tet& a, const Tet& b, const SideSigns& side_b,
                      const SideSigns& side_a) {
  // edge_edge[ea][eb] = orient3d(a_i, a_k, b_m, b_n) for a's edge ea = (i, k) and b's edge
  // eb = (m, n), computed when first needed. orient3d(b_m, b_n, a_i, a_k) is the same value
  // (an even permutation), so one table serves both directions.
  constexpr std::int8_t kUnknown = 2;
  std::array<std::array<std::int8_t, 6>, 6> edge_edge;
  for (auto& row : edge_edge) row.fill(kUnknown);
  const auto edge_edge_sign = [&](int ea, int eb) {
    std::int8_t& s = edge_edge[ea][eb];
    if (s == kUnknown) {
      s = static_cast<std::int8_t>(
          orient3d(a[kEdge[ea][0]], a[kEdge[ea][1]], b[kEdge[eb][0]], b[kEdge[eb][1]]));
    }
    return static_cast<int>(s);
  };
  // Edge e of `edges` against face j of `faces` (the other tet): the edge meets the face's
  // plane in one point (side signs not both zero and not both of one strict sign); the point
  // is in the closed triangle when the three orientations of the edge's line with the
  // triangle's directed edges are not of mixed strict signs.
  const auto edge_meets_face = [&](bool edge_of_a, int e, int j, const SideSigns& side) {
    const int s1 = side[j][kEdge[e][0]], s2 = side[j][kEdge[e][1]];
    if (s1 * s2 > 0 || (s1 == 0 && s2 == 0)) return false;
    bool positive = false, negative = false;
    for (int k = 0; k < 3; ++k) {
      const int u = kFace[j][k], w = kFace[j][(k + 1) % 3];
      const int face_edge = kEdgeIndex[u][w];
      const int direction = u < w ? 1 : -1;
      const int s =
          direction * (edge_of_a ? edge_edge_sign(e, face_edge) : edge_edge_sign(face_edge, e));
      positive = positive || s > 0;
      negative = negative || s < 0;
    }
    return !(positive && negative);
  };
  for (int j = 0; j < 4; ++j) {
    for (int e = 0; e < 6; ++e) {
      if (edge_meets_face(true, e, j, side_b) || edge_meets_face(false, e, j, side_a)) return true;
    }
  }
  return false;
}

}  // namespace

bool point_in_tet(const Vec3& p, const Tet& t, std::array<double, 4>* weights) {
  const int s = orientation(t);
  if (s == 0) return false;
  std::array<Orientation, 4> v;
  for (int i = 0; i < 4; ++i) {
    Tet r = t;
    r[i] = p;
    v[i] = orient3d_signed(r[0], r[1], r[2], r[3]);
    if (v[i].sign == -s) return false;
  }
  if (weights) {
    double sum = 0.0;
    for (int i = 0; i < 4; ++i) {
      // The floating-point V_i, oriented, and zero where the exact sign is zero (or where the
      // filter's value disagrees with the exact sign: then it is below round-off anyway).
      (*weights)[i] = v[i].sign == 0 ? 0.0 : std::max(0.0, s * v[i].value);
      sum += (*weights)[i];
    }
    if (sum > 0.0) {
      for (double& w : *weights) w /= sum;
    } else {
      // Only possible when every V_i is below round-off: weights from the exact signs.
      int nonzero = 0;
      for (const Orientation& o : v) nonzero += o.sign != 0;
      for (int i = 0; i < 4; ++i) (*weights)[i] = v[i].sign != 0 ? 1.0 / nonzero : 0.0;
    }
  }
  return true;
}

bool tets_intersect(const Tet& a_in, const Tet& b_in) {
  const int sa = orientation(a_in), sb = orientation(b_in);
  if (sa == 0 || sb == 0) return tets_intersect_degenerate(a_in, sa, b_in, sb);
  const Tet a = positively_oriented(a_in, sa), b = positively_oriented(b_in, sb);
  SideSigns side_b, side_a;
  const auto face_signs = [](const Tet& owner, const Tet& other, SideSigns& side) {
    for (int j = 0; j < 4; ++j) {
      const Vec3& f0 = owner[kFace[j][0]];
      const Vec3& f1 = owner[kFace[j][1]];
      const Vec3& f2 = owner[kFace[j][2]];
      for (int i = 0; i < 4; ++i) side[j][i] = orient3d(f0, f1, f2, other[i]);
      if (separating_face(side, j)) return false;
    }
    return true;
  };
  if (!face_signs(b, a, side_b) || !face_signs(a, b, side_a)) return false;
  for (int i = 0; i < 4; ++i) {
    if (vertex_inside(side_b, i) || vertex_inside(side_a, i)) return true;
  }
  return edges_meet_faces(a, b, side_b, side_a);
}

TetShape tet_shape(const Tet& t) {
  TetShape s;
  s.orientation = orientation(t);
  s.x = s.orientation < 0 ? positively_oriented(t, s.orientation) : t;
  s.magnitude = 0.0;
  for (const Vec3& v : t) {
    // std::max keeps the NaN when it comes second: a NaN coordinate disables the filter.
    for (int c = 0; c < 3; ++c) s.magnitude = std::max(s.magnitude, std::abs(v[c]));
    if (v.hasNaN()) s.magnitude = std::numeric_limits<double>::quiet_NaN();
  }
  for (int j = 0; j < 4; ++j) {
    const Vec3& x0 = s.x[kFace[j][0]];
    const Vec3 u = s.x[kFace[j][1]] - x0, v = s.x[kFace[j][2]] - x0;
    // n = u x v, each component one rounded difference of two rounded products (TetShape).
    s.normal[j] =
        Vec3(u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]);
    s.face_span[j] = u.cwiseAbs().cwiseMax(v.cwiseAbs());
    s.norm1[j] = s.normal[j].lpNorm<1>();
    s.lo[j] = HUGE_VAL;
    s.hi[j] = -HUGE_VAL;
    for (const Vec3& vertex : s.x) {
      const double d = s.normal[j].dot(vertex);
      s.lo[j] = std::min(s.lo[j], d);
      s.hi[j] = std::max(s.hi[j], d);
    }
  }
  return s;
}

namespace {

using predicates_detail::kEpsilon;
constexpr double gamma(int n) {
  return n * kEpsilon / (1 - n * kEpsilon);
}
// The face signs' bound (TetShape): orient3d's constant covers the stored normals' evaluation.
static_assert(predicates_detail::kOrient3dBound >
              6 * gamma(7) * (1 + kEpsilon) /
                  ((1 - kEpsilon) * (1 - kEpsilon) * (1 - kEpsilon) * (1 - kEpsilon) *
                   (1 - kEpsilon) * (1 - kEpsilon)));

// orient3d(face j of s, p) = n_j . (p - x_i), certified by the bound or else exact.
int face_sign(const TetShape& s, int j, const Vec3& p, TetTestStats* stats) {
  const Vec3& x0 = s.x[kFace[j][0]];
  const Vec3& n = s.normal[j];
  const Vec3& span = s.face_span[j];
  const double wx = p[0] - x0[0], wy = p[1] - x0[1], wz = p[2] - x0[2];
  const double det = n[0] * wx + n[1] * wy + n[2] * wz;
  const double mx = std::max(span[0], std::abs(wx));
  const double my = std::max(span[1], std::abs(wy));
  const double mz = std::max(span[2], std::abs(wz));
  const int sign = predicates_detail::orient3d_filtered_sign(det, mx, my, mz);
  if (sign != predicates_detail::kUndecided) return sign;
  if (stats) ++stats->face_sign_fallbacks;
  return predicates_detail::orient3d_exact(x0.data(), s.x[kFace[j][1]].data(),
                                           s.x[kFace[j][2]].data(), p.data());
}

// side[j][i] = face_sign(owner, j, other's vertex i), vertex by vertex; true as soon as a
// vertex of `other` is inside `owner` (the rest of `side` is then not computed).
bool face_signs_find_vertex_inside(const TetShape& owner, const TetShape& other, SideSigns& side,
                                   TetTestStats* stats) {
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) side[j][i] = face_sign(owner, j, other.x[i], stats);
    if (vertex_inside(side, i)) return true;
  }
  return false;
}

}  // namespace

bool tets_intersect_exact(const TetShape& a, const TetShape& b, TetTestStats* stats) {
  if (a.orientation == 0 || b.orientation == 0) return tets_intersect(a.x, b.x);
  SideSigns side_b, side_a;
  if (face_signs_find_vertex_inside(b, a, side_b, stats)) return true;
  for (int j = 0; j < 4; ++j) {
    if (separating_face(side_b, j)) return false;
  }
  if (face_signs_find_vertex_inside(a, b, side_a, stats)) return true;
  for (int j = 0; j < 4; ++j) {
    if (separating_face(side_a, j)) return false;
  }
  return edges_meet_faces(a.x, b.x, side_b, side_a);
}

namespace {

// Whether a face normal of `owner` separates `other` from it (see TetShape).
bool separated_by_faces_of(const TetShape& owner, const TetShape& other) {
  const double magnitude = owner.magnitude + other.magnitude;
  for (int j = 0; j < 4; ++j) {
    const Vec3& n = owner.normal[j];
    double lo = HUGE_VAL, hi = -HUGE_VAL;
    for (const Vec3& v : other.x) {
      const double d = n.dot(v);
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
    const double bound = 4e-16 * owner.norm1[j] * magnitude + 0x1p-1000;
    if (lo - owner.hi[j] > bound || owner.lo[j] - hi > bound) return true;
  }
  return false;
}

}  // namespace

bool tets_separated(const TetShape& a, const TetShape& b) {
  constexpr double kLimit = 0x1p250;
  // Not "> kLimit": a NaN magnitude fails the test too.
  if (!(a.magnitude <= kLimit && b.magnitude <= kLimit)) return false;
  return separated_by_faces_of(a, b) || separated_by_faces_of(b, a);
}

bool segment_intersects_triangle(const Vec3& p, const Vec3& q, const Vec3& t0, const Vec3& t1,
                                 const Vec3& t2) {
  const int op = orient3d(t0, t1, t2, p), oq = orient3d(t0, t1, t2, q);
  if (op * oq > 0) return false;
  if (op != 0 || oq != 0) {
    // The triangle is not degenerate (else every orient3d with it is zero) and pq meets its
    // plane in one point: inside the closed triangle unless the signs are mixed.
    const int s0 = orient3d(p, q, t0, t1), s1 = orient3d(p, q, t1, t2), s2 = orient3d(p, q, t2, t0);
    const bool positive = s0 > 0 || s1 > 0 || s2 > 0, negative = s0 < 0 || s1 < 0 || s2 < 0;
    return !(positive && negative);
  }
  const int k = drop_axis(t0, t1, t2);
  if (k < 0) {
    // A degenerate triangle is the union of its edges.
    return segments_intersect(p, q, t0, t1) || segments_intersect(p, q, t1, t2) ||
           segments_intersect(p, q, t2, t0);
  }
  return segment_triangle_2d(p, q, t0, t1, t2, (k + 1) % 3, (k + 2) % 3);
}

bool segments_intersect(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b) {
  if (orient3d(p, q, a, b) != 0) return false;  // not coplanar
  // A projection that is one-to-one on a plane through all four points: that of a
  // non-collinear triple among them.
  const std::array<std::array<const Vec3*, 3>, 4> triples = {
      {{&p, &q, &a}, {&p, &q, &b}, {&a, &b, &p}, {&a, &b, &q}}};
  for (const auto& t : triples) {
    const int k = drop_axis(*t[0], *t[1], *t[2]);
    if (k >= 0) return segments_intersect_2d(p, q, a, b, (k + 1) % 3, (k + 2) % 3);
  }
  // All four on one line: compare extents on a coordinate along which two of them differ
  // (the line is not perpendicular to it); all four equal if there is none.
  for (int c = 0; c < 3; ++c) {
    if (p[c] != q[c] || p[c] != a[c] || p[c] != b[c]) {
      return !(std::max(p[c], q[c]) < std::min(a[c], b[c]) ||
               std::max(a[c], b[c]) < std::min(p[c], q[c]));
    }
  }
  return true;
}

bool segment_crosses_triangle(const Vec3& p, const Vec3& q, const Vec3& t0, const Vec3& t1,
                              const Vec3& t2, SegmentCrossing& crossing) {
  const Orientation op = orient3d_signed(t0, t1, t2, p), oq = orient3d_signed(t0, t1, t2, q);
  if (op.sign * oq.sign > 0 || (op.sign == 0 && oq.sign == 0)) return false;
  const std::array<Orientation, 3> s = {
      orient3d_signed(p, q, t1, t2), orient3d_signed(p, q, t2, t0), orient3d_signed(p, q, t0, t1)};
  bool positive = false, negative = false;
  for (const Orientation& o : s) {
    positive = positive || o.sign > 0;
    negative = negative || o.sign < 0;
  }
  if (positive && negative) return false;
  // t from the plane distances, exactly 0 or 1 where an endpoint lies in the plane.
  if (op.sign == 0) {
    crossing.t = 0.0;
  } else if (oq.sign == 0) {
    crossing.t = 1.0;
  } else {
    crossing.t = std::clamp(op.value / (op.value - oq.value), 0.0, 1.0);
  }
  const int orientation_sign = positive ? 1 : -1;
  double sum = 0.0;
  for (int k = 0; k < 3; ++k) {
    crossing.lambda[k] = s[k].sign == 0 ? 0.0 : std::max(0.0, orientation_sign * s[k].value);
    sum += crossing.lambda[k];
  }
  if (sum > 0.0) {
    for (double& l : crossing.lambda) l /= sum;
  } else {
    int nonzero = 0;
    for (const Orientation& o : s) nonzero += o.sign != 0;
    for (int k = 0; k < 3; ++k) crossing.lambda[k] = s[k].sign != 0 ? 1.0 / nonzero : 0.0;
  }
  return true;
}

}  // namespace odestudy
