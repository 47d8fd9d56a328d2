// The collision narrow phase against CGAL's exact answers (CGAL 5.5,
// Exact_predicates_exact_constructions_kernel: do_intersect on Tetrahedron_3, Triangle_3 and
// Segment_3, orientation, bounded_side), on random and near-degenerate configurations: points
// on a coarse lattice (so that shared vertices, shared edges, coplanar faces, touching at a
// point and collinear edges are frequent), the same pairs with vertices moved by one ulp or
// by 2^-40 (denormals among them, next to zero), tets with vertices copied from the other tet
// (and some of those moved by a hair), and random tets in general position. Every answer must equal
// CGAL's. The only file that includes CGAL in the tests (slow to compile); it is built as its own
// object library with CGAL's flags.
#include <gtest/gtest.h>

#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/intersections.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "odestudy/collision/narrow_phase.hpp"
#include "odestudy/collision/predicates.hpp"

namespace odestudy {
namespace {

using Kernel = CGAL::Exact_predicates_exact_constructions_kernel;
using Point = Kernel::Point_3;

Point to_cgal(const Vec3& p) {
  return Point(p.x(), p.y(), p.z());
}
Kernel::Tetrahedron_3 to_cgal(const Tet& t) {
  return {to_cgal(t[0]), to_cgal(t[1]), to_cgal(t[2]), to_cgal(t[3])};
}
bool degenerate(const Tet& t) {
  return to_cgal(t).is_degenerate();
}

// Configurations built to be degenerate or nearly so.
class Generator {
 public:
  explicit Generator(unsigned seed) : g_(seed) {}

  // A lattice point {0, .., 3}^3 / 4 (exactly representable), or a random point.
  Vec3 lattice() {
    std::uniform_int_distribution<int> i(0, 3);
    return Vec3(i(g_), i(g_), i(g_)) * 0.25;
  }
  Vec3 random() {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    return Vec3(u(g_), u(g_), u(g_));
  }
  // One coordinate moved by one ulp, by 2^-40, or left as it is.
  Vec3 perturbed(Vec3 p) {
    std::uniform_int_distribution<int> kind(0, 4), axis(0, 2);
    const int a = axis(g_);
    switch (kind(g_)) {
      case 0:
        p[a] = std::nextafter(p[a], 2.0);
        break;
      case 1:
        p[a] = std::nextafter(p[a], -2.0);
        break;
      case 2:
        p[a] += std::ldexp(1.0, -40);
        break;
      case 3:
        p[a] -= std::ldexp(1.0, -40);
        break;
      default:
        break;
    }
    return p;
  }
  // A pair of tets: lattice, lattice sharing 1-3 vertices, perturbed, or random.
  std::pair<Tet, Tet> pair(int kind) {
    Tet a, b;
    for (Vec3& v : a) v = kind == 3 ? random() : lattice();
    for (Vec3& v : b) v = kind == 3 ? random() : lattice();
    if (kind == 1) {
      // 1 to 3 vertices of a copied into b, in half of the pairs then moved by an ulp or
      // 2^-40: touching, or missing by a hair.
      std::uniform_int_distribution<int> shared(1, 3), index(0, 3), coin(0, 1);
      const bool move = coin(g_) == 1;
      for (int s = shared(g_); s > 0; --s) {
        const int i = index(g_);
        b[i] = a[index(g_)];
        if (move) b[i] = perturbed(b[i]);
      }
    }
    if (kind == 2) {
      for (Vec3& v : b) v = perturbed(v);
    }
    return {a, b};
  }
  std::mt19937& engine() { return g_; }

 private:
  std::mt19937 g_;
};

struct Tally {
  long tried = 0, intersecting = 0, disagreements = 0, filter_rejected = 0;
};

TEST(CollisionCgalOracle, TetTetEqualsCgalExactAnswer) {
  Generator gen(2024);
  Tally kinds[4];
  const char* names[4] = {"lattice", "shared vertices", "perturbed", "random"};
  long degenerate_skipped = 0;
  for (int trial = 0; trial < 32000; ++trial) {
    const int kind = trial % 4;
    const auto [a, b] = gen.pair(kind);
    if (degenerate(a) || degenerate(b)) {
      ++degenerate_skipped;  // CGAL's precondition; flat tets are the next test's
      continue;
    }
    const bool expected = CGAL::do_intersect(to_cgal(a), to_cgal(b));
    Tally& t = kinds[kind];
    ++t.tried;
    t.intersecting += expected;
    const bool found = tets_intersect(a, b);
    if (found != expected) {
      ++t.disagreements;
      ADD_FAILURE() << names[kind] << " pair " << trial << ": ours " << found << ", CGAL "
                    << expected;
    }
    EXPECT_EQ(tets_intersect(b, a), expected) << "not symmetric: " << trial;
    // The separating-plane filter: never a rejection of a pair CGAL finds intersecting.
    const TetShape sa = tet_shape(a), sb = tet_shape(b);
    const bool rejected = tets_separated(sa, sb);
    EXPECT_FALSE(rejected && expected) << names[kind] << " pair " << trial << " rejected";
    EXPECT_EQ(tets_separated(sb, sa), rejected) << "filter not symmetric: " << trial;
    EXPECT_EQ(tets_intersect(sa, sb), expected) << "filtered test: " << trial;
    EXPECT_EQ(tets_intersect_exact(sa, sb), expected) << "per-tet data: " << trial;
    EXPECT_EQ(tets_intersect_exact(sb, sa), expected) << "per-tet data: " << trial;
    t.filter_rejected += rejected;
  }
  for (int k = 0; k < 4; ++k) {
    std::printf(
        "tet-tet %-16s tried %6ld  intersecting %6ld  disagreements %ld  filter rejected %ld\n",
        names[k], kinds[k].tried, kinds[k].intersecting, kinds[k].disagreements,
        kinds[k].filter_rejected);
    // The filter must decide a real share of the disjoint pairs to be tested at all.
    EXPECT_GT(kinds[k].filter_rejected, (kinds[k].tried - kinds[k].intersecting) / 10) << names[k];
    // Each kind must give a real mix of answers to mean anything.
    EXPECT_GT(kinds[k].tried, 4000);
    EXPECT_GT(kinds[k].intersecting, kinds[k].tried / 20) << names[k];
    EXPECT_LT(kinds[k].intersecting, kinds[k].tried - kinds[k].tried / 20) << names[k];
  }
  std::printf("tet-tet degenerate pairs skipped %ld\n", degenerate_skipped);
}

// Pairs whose face signs are within round-off of zero, so that the face signs' bound cannot
// certify them and tets_intersect_exact falls back to the exact orient3d: a random tet b and
// a tet a with a face or a vertex in a face plane of b (affine combinations of that face's
// vertices, rounded: on the plane up to round-off), in half of the pairs moved by an ulp or
// 2^-40, or a face of b shared outright. Every answer must equal CGAL's and the plain test's,
// and the fallback must have been taken (else these pairs would not test it).
TEST(CollisionCgalOracle, TetTetWithFaceSignsAtRoundOffEqualsCgal) {
  Generator gen(31);
  std::uniform_real_distribution<double> weight(-0.5, 1.5);
  std::uniform_int_distribution<int> face(0, 3), kind(0, 2), coin(0, 1);
  constexpr int kFace[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  long tried = 0, intersecting = 0, pairs_with_fallback = 0;
  TetTestStats total;
  for (int trial = 0; trial < 6000; ++trial) {
    Tet b;
    for (Vec3& v : b) v = gen.random();
    const auto& f = kFace[face(gen.engine())];
    const auto in_plane = [&] {
      const double w1 = weight(gen.engine()), w2 = weight(gen.engine());
      return Vec3((1 - w1 - w2) * b[f[0]] + w1 * b[f[1]] + w2 * b[f[2]]);
    };
    Tet a;
    for (Vec3& v : a) v = gen.random();
    switch (kind(gen.engine())) {
      case 0:  // a vertex in the plane
        a[0] = in_plane();
        break;
      case 1:  // a face in the plane (coplanar faces)
        for (int k = 0; k < 3; ++k) a[k] = in_plane();
        break;
      default:  // b's face shared
        for (int k = 0; k < 3; ++k) a[k] = b[f[k]];
        break;
    }
    if (coin(gen.engine()) == 1) {
      for (Vec3& v : a) v = gen.perturbed(v);
    }
    if (degenerate(a) || degenerate(b)) continue;
    const bool expected = CGAL::do_intersect(to_cgal(a), to_cgal(b));
    ++tried;
    intersecting += expected;
    TetTestStats stats;
    const TetShape sa = tet_shape(a), sb = tet_shape(b);
    EXPECT_EQ(tets_intersect_exact(sa, sb, &stats), expected) << "trial " << trial;
    EXPECT_EQ(tets_intersect_exact(sb, sa, &stats), expected) << "trial " << trial;
    EXPECT_EQ(tets_intersect(a, b), expected) << "plain, trial " << trial;
    EXPECT_EQ(tets_intersect(sa, sb), expected) << "filtered, trial " << trial;
    pairs_with_fallback += stats.face_sign_fallbacks > 0;
    total.face_sign_fallbacks += stats.face_sign_fallbacks;
  }
  std::printf("round-off pairs tried %ld  intersecting %ld  with a fallback %ld  fallbacks %ld\n",
              tried, intersecting, pairs_with_fallback, total.face_sign_fallbacks);
  EXPECT_GT(tried, 5000);
  EXPECT_GT(intersecting, tried / 10);
  EXPECT_LT(intersecting, tried - tried / 10);
  // Most pairs put a sign at round-off where the test gets to it (an early return may come first).
  EXPECT_GT(pairs_with_fallback, tried / 4);
}

TEST(CollisionCgalOracle, FlatTetsEqualTheirTrianglesInCgal) {
  // A flat tet (zero volume) is the union of its four triangles: against a tet, CGAL's
  // Triangle_3 / Tetrahedron_3 test on its non-degenerate triangles, against a flat tet the
  // Triangle_3 / Triangle_3 test.
  Generator gen(7);
  std::uniform_int_distribution<int> plane_value(0, 3);
  long tried = 0, intersecting = 0, filter_rejected = 0;
  constexpr int kFace[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  const auto triangles = [&](const Tet& t) {
    std::vector<Kernel::Triangle_3> r;
    for (const auto& f : kFace) {
      Kernel::Triangle_3 tri(to_cgal(t[f[0]]), to_cgal(t[f[1]]), to_cgal(t[f[2]]));
      if (!tri.is_degenerate()) r.push_back(tri);
    }
    return r;
  };
  for (int trial = 0; trial < 6000; ++trial) {
    Tet a, b;
    // a flat: four lattice points in a lattice plane x, y or z = const.
    const int axis = trial % 3;
    const double value = 0.25 * plane_value(gen.engine());
    for (Vec3& v : a) {
      v = gen.lattice();
      v[axis] = value;
    }
    for (Vec3& v : b) v = gen.lattice();
    const bool both_flat = trial % 4 == 0;
    if (both_flat) {
      for (Vec3& v : b) v[(axis + 1) % 3] = value;
    }
    const auto ta = triangles(a);
    if (ta.empty() || !degenerate(a)) continue;
    if (both_flat != degenerate(b)) continue;
    bool expected = false;
    if (both_flat) {
      const auto tb = triangles(b);
      if (tb.empty()) continue;
      for (const auto& x : ta)
        for (const auto& y : tb) expected = expected || CGAL::do_intersect(x, y);
    } else {
      for (const auto& x : ta) expected = expected || CGAL::do_intersect(x, to_cgal(b));
    }
    ++tried;
    intersecting += expected;
    EXPECT_EQ(tets_intersect(a, b), expected) << "trial " << trial;
    EXPECT_EQ(tets_intersect(b, a), expected) << "trial " << trial;
    EXPECT_EQ(tets_intersect_exact(tet_shape(a), tet_shape(b)), expected) << "trial " << trial;
    EXPECT_EQ(tets_intersect_exact(tet_shape(b), tet_shape(a)), expected) << "trial " << trial;
    const bool rejected = tets_separated(tet_shape(a), tet_shape(b));
    EXPECT_FALSE(rejected && expected) << "flat pair " << trial << " rejected";
    filter_rejected += rejected;
  }
  std::printf("flat tets tried %ld  intersecting %ld  filter rejected %ld\n", tried, intersecting,
              filter_rejected);
  EXPECT_GT(tried, 3000);
  EXPECT_GT(intersecting, tried / 10);
  EXPECT_LT(intersecting, tried - tried / 10);
}

TEST(CollisionCgalOracle, SegmentTrianglePointTetAndOrientationEqualCgal) {
  Generator gen(99);
  long segment_tried = 0, segment_hits = 0, point_tried = 0, point_inside = 0;
  for (int trial = 0; trial < 30000; ++trial) {
    const bool perturb = trial % 2 == 1;
    auto pick = [&] { return perturb ? gen.perturbed(gen.lattice()) : gen.lattice(); };
    const Vec3 p = pick(), q = pick(), t0 = pick(), t1 = pick(), t2 = pick(), t3 = pick();
    EXPECT_EQ(orient3d(t0, t1, t2, p), static_cast<int>(CGAL::orientation(to_cgal(t0), to_cgal(t1),
                                                                          to_cgal(t2), to_cgal(p))))
        << trial;
    const Kernel::Triangle_3 tri(to_cgal(t0), to_cgal(t1), to_cgal(t2));
    if (!tri.is_degenerate() && p != q) {
      const bool expected = CGAL::do_intersect(Kernel::Segment_3(to_cgal(p), to_cgal(q)), tri);
      ++segment_tried;
      segment_hits += expected;
      EXPECT_EQ(segment_intersects_triangle(p, q, t0, t1, t2), expected) << trial;
      SegmentCrossing crossing;
      const bool crosses = segment_crosses_triangle(p, q, t0, t1, t2, crossing);
      // The transversal crossing is the intersection when pq is not in the triangle's plane.
      if (CGAL::orientation(to_cgal(t0), to_cgal(t1), to_cgal(t2), to_cgal(p)) != CGAL::COPLANAR ||
          CGAL::orientation(to_cgal(t0), to_cgal(t1), to_cgal(t2), to_cgal(q)) != CGAL::COPLANAR) {
        EXPECT_EQ(crosses, expected) << trial;
      } else {
        EXPECT_FALSE(crosses) << trial;
      }
    }
    const Tet tet = {t0, t1, t2, t3};
    if (!degenerate(tet)) {
      const bool expected = to_cgal(tet).bounded_side(to_cgal(p)) != CGAL::ON_UNBOUNDED_SIDE;
      ++point_tried;
      point_inside += expected;
      EXPECT_EQ(point_in_tet(p, tet), expected) << trial;
    }
  }
  std::printf("segment-triangle tried %ld  hits %ld;  point-in-tet tried %ld  inside %ld\n",
              segment_tried, segment_hits, point_tried, point_inside);
  EXPECT_GT(segment_hits, segment_tried / 20);
  EXPECT_GT(point_inside, point_tried / 20);
}

TEST(CollisionCgalOracle, OrientationsEqualCgalOverTheWholeExponentRange) {
  // d = a + s (b - a) + t (c - a) evaluated in floating point: nearly coplanar, the plain
  // determinant's sign often wrong. Coordinates of one scale 2^e per configuration (e from
  // -1074 to 1000, so denormals and huge values take the big-integer path), or of mixed
  // scales within a point (differences of two components), plus exact copies of a.
  std::mt19937_64 g(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-1074, 1000), small(-60, 60), kind(0, 3);
  long tried = 0, zero = 0;
  for (int trial = 0; trial < 40000; ++trial) {
    const int k = kind(g);
    const int e = k == 0 ? exponent(g) : small(g);
    const auto coordinate = [&] {
      const double x = std::ldexp(u(g), k == 1 ? small(g) : e);
      return k == 2 ? std::ldexp(std::round(std::ldexp(x, -e + 20)), e - 20) : x;
    };
    const Vec3 a(coordinate(), coordinate(), coordinate()),
        b(coordinate(), coordinate(), coordinate()), c(coordinate(), coordinate(), coordinate());
    const double s = u(g), t = u(g);
    Vec3 d = a + s * (b - a) + t * (c - a);
    if (k == 3) d = trial % 2 ? a : b;  // a repeated point: exactly zero
    if (!d.allFinite()) continue;
    const int expected =
        static_cast<int>(CGAL::orientation(to_cgal(a), to_cgal(b), to_cgal(c), to_cgal(d)));
    ++tried;
    zero += expected == 0;
    EXPECT_EQ(orient3d(a, b, c, d), expected) << "trial " << trial;
    // orient2d on the first two coordinates against CGAL's 2D orientation.
    using Point2 = Kernel::Point_2;
    EXPECT_EQ(orient2d(a.x(), a.y(), b.x(), b.y(), d.x(), d.y()),
              static_cast<int>(CGAL::orientation(Point2(a.x(), a.y()), Point2(b.x(), b.y()),
                                                 Point2(d.x(), d.y()))))
        << "trial " << trial;
  }
  std::printf("orientation tried %ld  zero %ld\n", tried, zero);
  EXPECT_GT(tried, 35000);
  EXPECT_GT(zero, 5000);
}

}  // namespace
}  // namespace odestudy
