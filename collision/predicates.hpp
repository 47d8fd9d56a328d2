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
// determinant with its forward error bound, errbound = (7 + 56 eps) eps x permanent for
// orient3d and (3 + 16 eps) eps x permanent for orient2d (eps = 2^-53, the permanent being
// the determinant with every product replaced by its absolute value); when |det| exceeds the
// bound its sign is the exact one. Otherwise the determinant is evaluated exactly as a
// floating-point expansion (a sum of nonoverlapping doubles, Shewchuk's Two-Sum,
// Two-Product, Scale-Expansion and Fast-Expansion-Sum), whose largest component carries the
// sign. The exact stage takes a few microseconds and runs only for (nearly) degenerate
// inputs: coplanar points, shared vertices, touching tets.
//
// Why our own and not CGAL's Exact_predicates_inexact_constructions_kernel: the filter is
// inlined into the narrow phase's loops (no call, no conversion to CGAL points), no
// translation unit of the library includes CGAL (it is slow to compile, and CI compiles
// everything twice), and the tests then check these predicates and the tet-tet test built on
// them against CGAL's exact kernel, an independent implementation, instead of against
// themselves. Requirements: IEEE double arithmetic with round-to-nearest-even (x86-64 SSE2,
// AArch64), no extended precision; the exact stage (predicates.cpp) is compiled with
// -ffp-contract=off so that no multiply-add fusion breaks Dekker's splitting. Both stages
// guard against underflow and overflow (which void Shewchuk's bounds): the filter decides
// only when every difference is zero or of magnitude in [2^-300, 2^300], the expansions run
// only when every coordinate is in [2^-250, 2^250], and anything else (denormals, huge
// values) is evaluated with big integers: the sign is exact for every finite input, and 0
// for a non-finite one.
#pragma once

#include <Eigen/Core>

#include <cmath>

namespace odestudy {

namespace predicates_detail {

inline constexpr double kEpsilon = 0x1p-53;  // half an ulp of 1: the unit round-off
inline constexpr double kOrient3dBound = (7.0 + 56.0 * kEpsilon) * kEpsilon;
inline constexpr double kOrient2dBound = (3.0 + 16.0 * kEpsilon) * kEpsilon;

// The exact signs (expansion arithmetic), out of line.
int orient3d_exact(const double* a, const double* b, const double* c, const double* d);
int orient2d_exact(double ax, double ay, double bx, double by, double cx, double cy);

inline int sign_of(double x) {
  return (x > 0.0) - (x < 0.0);
}

// The filter's bound assumes every rounding relative: no product may underflow or overflow.
// With every difference zero or of magnitude in [low, high] ([2^-300, 2^300] for orient3d,
// [2^-500, 2^500] for orient2d) none does: a nonzero product of three differences (or of a
// difference and a 2x2 minor, itself a multiple of ulp(2^-600)) stays above 2^-960 and below
// 2^910.
template <class... T>
bool in_filter_range(double low, double high, T... differences) {
  const auto ok = [&](double v) {
    const double m = std::abs(v);
    return m == 0.0 || (m >= low && m <= high);
  };
  return (ok(differences) && ...);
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
  const double caydaz = cay * daz, cazday = caz * day;
  const double cazdax = caz * dax, caxdaz = cax * daz;
  const double caxday = cax * day, caydax = cay * dax;
  const double det = bax * (caydaz - cazday) + bay * (cazdax - caxdaz) + baz * (caxday - caydax);
  const double permanent = (std::abs(caydaz) + std::abs(cazday)) * std::abs(bax) +
                           (std::abs(cazdax) + std::abs(caxdaz)) * std::abs(bay) +
                           (std::abs(caxday) + std::abs(caydax)) * std::abs(baz);
  const double bound = predicates_detail::kOrient3dBound * permanent;
  if ((det > bound || -det > bound) &&
      predicates_detail::in_filter_range(0x1p-300, 0x1p300, bax, bay, baz, cax, cay, caz, dax, day,
                                         daz)) {
    return {predicates_detail::sign_of(det), det};
  }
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
  const double l = bax * cay, r = bay * cax;
  const double det = l - r;
  const double bound = predicates_detail::kOrient2dBound * (std::abs(l) + std::abs(r));
  if ((det > bound || -det > bound) &&
      predicates_detail::in_filter_range(0x1p-500, 0x1p500, bax, bay, cax, cay)) {
    return predicates_detail::sign_of(det);
  }
  return predicates_detail::orient2d_exact(ax, ay, bx, by, cx, cy);
}

// orient2d of 3D points projected on the coordinates (i, j).
inline int orient2d(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                    int i, int j) {
  return orient2d(a[i], a[j], b[i], b[j], c[i], c[j]);
}

}  // namespace odestudy
