// Exact orientation predicates for the narrow phase: the sign of
//
//   orient3d(a, b, c, d) = det[b - a, c - a, d - a] = 6 x the signed volume of the tet abcd,
//
// positive when d lies on the side of the normal (b - a) x (c - a), i.e. when (a, b, c, d) is
// a positively oriented tet (CGAL's orientation(a, b, c, d) == POSITIVE), and of
//
//   orient2d(a, b, c) = det[b - a, c - a]   on two chosen coordinates of 3D points,
//
// decided exactly for every pair of double inputs, as if evaluated in real arithmetic.
//
// Method (J. R. Shewchuk, "Adaptive precision floating-point arithmetic and fast robust
// geometric predicates", Discrete Comput. Geom. 18, 1997): a floating-point filter first, the
// determinant with a forward error bound; when |det| exceeds the bound its sign is the exact
// one. Shewchuk's bound is (7 + 56 eps) eps x permanent for orient3d and (3 + 16 eps) eps x
// permanent for orient2d (eps = 2^-53, the permanent the determinant with every product
// replaced by its absolute value). Each of orient3d's six products has one factor from each
// coordinate axis, so permanent <= 6 mx my mz with m_k the largest |difference| along axis k:
// the filter uses the bound 5e-15 mx my mz (> 6 (7 + 56 eps) eps (1 + 3 eps), the last factor
// for the rounding of mx my mz), and for orient2d 7e-16 mx my (> 2 (3 + 16 eps) eps (1 + 2
// eps)): nine absolute values and a few comparisons instead of the permanent (the idea of
// CGAL's semi-static filters). A zero m_k makes the determinant exactly zero. The bounds
// assume no product under- or overflows: they are trusted only when every m_k lies in
// [2^-300, 2^300] (orient2d: [2^-500, 2^500]); there a product that still underflows (one
// tiny factor) errs by at most 2^-1075 times a factor <= m_k, below 2^-470 of the bound.
// Otherwise the determinant is evaluated exactly as a floating-point expansion (a sum of
// nonoverlapping doubles, Shewchuk's Two-Sum, Two-Product, Scale-Expansion and
// Fast-Expansion-Sum), whose largest component carries the sign. The exact stage runs only
// for (nearly) degenerate inputs: coplanar points, shared vertices, touching tets.
//
// Why our own and not CGAL's Exact_predicates_inexact_constructions_kernel: the filter is
// inlined into the narrow phase's loops (no call, no conversion to CGAL points), no
// translation unit of the library includes CGAL (it is slow to compile, and CI compiles
// everything twice), and the tests then check these predicates and the tet-tet test built on
// them against CGAL's exact kernel, an independent implementation, instead of against
// themselves. Requirements: IEEE double arithmetic with round-to-nearest-even (x86-64 SSE2,
// AArch64), no extended precision; the exact stage (predicates.cpp) is compiled with
// -ffp-contract=off so that no multiply-add fusion breaks Dekker's splitting. The expansions
// run only when every coordinate is in [2^-250, 2^250] (where they cannot underflow either),
// and anything else (denormals, huge values) is evaluated with big integers: the sign is exact
// for every finite input, and 0 for a non-finite one.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>

namespace odestudy {

namespace predicates_detail {

inline constexpr double kEpsilon = 0x1p-53;  // half an ulp of 1: the unit round-off
inline constexpr double kOrient3dBound = 5e-15;
inline constexpr double kOrient2dBound = 7e-16;
static_assert(kOrient3dBound > 6 * (7 + 56 * kEpsilon) * kEpsilon * (1 + 3 * kEpsilon));
static_assert(kOrient2dBound > 2 * (3 + 16 * kEpsilon) * kEpsilon * (1 + 2 * kEpsilon));

// The exact signs (expansion arithmetic), out of line.
int orient3d_exact(const double* a, const double* b, const double* c, const double* d);
int orient2d_exact(double ax, double ay, double bx, double by, double cx, double cy);

inline int sign_of(double x) {
  return (x > 0.0) - (x < 0.0);
}

inline constexpr int kUndecided = 2;

// The semi-static filter's verdict on an orient3d value det whose differences have the
// largest magnitudes mx, my, mz per axis (any evaluation of the same operation tree; see
// above): 0 when a maximum is 0 (every product has a zero factor), the exact sign when |det|
// exceeds the bound inside the trusted exponent range, kUndecided otherwise.
inline int orient3d_filtered_sign(double det, double mx, double my, double mz) {
  const double low = std::min({mx, my, mz}), high = std::max({mx, my, mz});
  if (low == 0.0) return 0;
  if (low >= 0x1p-300 && high <= 0x1p300) {
    const double bound = kOrient3dBound * mx * my * mz;
    if (det > bound || -det > bound) return sign_of(det);
  }
  return kUndecided;
}

}  // namespace predicates_detail

// A determinant's floating-point value beside its exact sign. `value` is the plain
// floating-point determinant (for weights and interpolation); `sign` is exact and always
// agrees with the sign of `value` when the filter decided.
struct Orientation {
  int sign = 0;
  double value = 0.0;
};

// orient3d with its exact sign (points as three consecutive doubles).
inline Orientation orient3d_signed(const double* a, const double* b, const double* c,
                                   const double* d) {
  const double bax = b[0] - a[0], bay = b[1] - a[1], baz = b[2] - a[2];
  const double cax = c[0] - a[0], cay = c[1] - a[1], caz = c[2] - a[2];
  const double dax = d[0] - a[0], day = d[1] - a[1], daz = d[2] - a[2];
  // det = bax (cay daz - caz day) + bay (caz dax - cax daz) + baz (cax day - cay dax)
  const double det =
      bax * (cay * daz - caz * day) + bay * (caz * dax - cax * daz) + baz * (cax * day - cay * dax);
  const double mx = std::max({std::abs(bax), std::abs(cax), std::abs(dax)});
  const double my = std::max({std::abs(bay), std::abs(cay), std::abs(day)});
  const double mz = std::max({std::abs(baz), std::abs(caz), std::abs(daz)});
  const int sign = predicates_detail::orient3d_filtered_sign(det, mx, my, mz);
  if (sign == 0) return {0, 0.0};  // every product has a zero factor
  if (sign != predicates_detail::kUndecided) return {sign, det};
  return {predicates_detail::orient3d_exact(a, b, c, d), det};
}

inline int orient3d(const double* a, const double* b, const double* c, const double* d) {
  return orient3d_signed(a, b, c, d).sign;
}

inline Orientation orient3d_signed(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                   const Eigen::Vector3d& c, const Eigen::Vector3d& d) {
  return orient3d_signed(a.data(), b.data(), c.data(), d.data());
}

inline int orient3d(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                    const Eigen::Vector3d& d) {
  return orient3d_signed(a.data(), b.data(), c.data(), d.data()).sign;
}

// orient2d of the points (ax, ay), (bx, by), (cx, cy): det[b - a, c - a], exact sign.
inline int orient2d(double ax, double ay, double bx, double by, double cx, double cy) {
  const double bax = bx - ax, bay = by - ay, cax = cx - ax, cay = cy - ay;
  const double det = bax * cay - bay * cax;
  const double mx = std::max(std::abs(bax), std::abs(cax));
  const double my = std::max(std::abs(bay), std::abs(cay));
  const double low = std::min(mx, my), high = std::max(mx, my);
  if (low == 0.0) return 0;
  if (low >= 0x1p-500 && high <= 0x1p500) {
    const double bound = predicates_detail::kOrient2dBound * mx * my;
    if (det > bound || -det > bound) return predicates_detail::sign_of(det);
  }
  return predicates_detail::orient2d_exact(ax, ay, bx, by, cx, cy);
}

// orient2d of 3D points projected on the coordinates (i, j).
inline int orient2d(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                    int i, int j) {
  return orient2d(a[i], a[j], b[i], b[j], c[i], c[j]);
}

}  // namespace odestudy
