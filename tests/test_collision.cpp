// The collision library (collision/): exact predicates against exact integer arithmetic, the
// spatial hash's cells and buckets, the broad phases against brute force over all pairs (table
// sizes 1, 7 and primes, cell sizes 0.25 .. 4 x the mean edge length, negative coordinates,
// self-collision), the response on planar contacts (exact depth), on a thin slab (the naive
// force flips, the consistent one does not), momentum, every counter against a hand count,
// and the linearization against finite differences. The CGAL oracle for the tet-tet test is
// in test_collision_cgal.cpp.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <tuple>

#include "odestudy/collision/box_mesh.hpp"
#include "odestudy/collision/detection.hpp"
#include "odestudy/collision/predicates.hpp"
#include "odestudy/collision/response.hpp"

namespace odestudy {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// ---- predicates --------------------------------------------------------------------------

__extension__ using Int128 = __int128;

// det[b - a, c - a, d - a] exactly, for integer coordinates below 2^25 in magnitude.
Int128 orient3d_integer(const std::array<std::int64_t, 3>& a, const std::array<std::int64_t, 3>& b,
                        const std::array<std::int64_t, 3>& c,
                        const std::array<std::int64_t, 3>& d) {
  Int128 u[3], v[3], w[3];
  for (int k = 0; k < 3; ++k) {
    u[k] = b[k] - a[k];
    v[k] = c[k] - a[k];
    w[k] = d[k] - a[k];
  }
  return u[0] * (v[1] * w[2] - v[2] * w[1]) + u[1] * (v[2] * w[0] - v[0] * w[2]) +
         u[2] * (v[0] * w[1] - v[1] * w[0]);
}

int sign(Int128 x) {
  return (x > 0) - (x < 0);
}

TEST(CollisionPredicates, Orient3dIsExactOnCoplanarAndNearlyCoplanarPoints) {
  // Integer points (|x| < 2^24) scaled by 2^-s (exact): d exactly coplanar with a, b, c
  // (b + c - a, 2 b - a, a + b - c), or moved off the plane by one unit in one coordinate.
  // The products exceed 2^53, so the plain determinant of a coplanar set is often nonzero:
  // every coplanar case is decided by the exact stage, and every answer must agree with
  // 128-bit integer arithmetic. The exact stage is also checked directly on every case.
  std::mt19937_64 g(11);
  std::uniform_int_distribution<std::int64_t> coordinate(-(1 << 22), 1 << 22);
  int coplanar = 0, plain_wrong = 0;
  for (int trial = 0; trial < 30000; ++trial) {
    std::array<std::array<std::int64_t, 3>, 4> p;
    for (int i = 0; i < 3; ++i)
      for (auto& x : p[i]) x = coordinate(g);
    for (int k = 0; k < 3; ++k) {
      const std::int64_t a = p[0][k], b = p[1][k], c = p[2][k];
      p[3][k] = trial % 3 == 0 ? b + c - a : trial % 3 == 1 ? 2 * b - a : a + b - c;
    }
    if (trial % 5 >= 3) p[3][trial % 3] += trial % 2 ? 1 : -1;
    const double scale = std::ldexp(1.0, -static_cast<int>(trial % 40));
    std::array<Vec3, 4> x;
    for (int i = 0; i < 4; ++i) {
      x[i] = Vec3(p[i][0] * scale, p[i][1] * scale, p[i][2] * scale);
    }
    const int expected = sign(orient3d_integer(p[0], p[1], p[2], p[3]));
    coplanar += expected == 0;
    EXPECT_EQ(orient3d(x[0], x[1], x[2], x[3]), expected) << "trial " << trial;
    EXPECT_EQ(predicates_detail::orient3d_exact(x[0].data(), x[1].data(), x[2].data(), x[3].data()),
              expected)
        << "trial " << trial;
    // Any even permutation gives the same sign, an odd one the opposite.
    EXPECT_EQ(orient3d(x[1], x[0], x[2], x[3]), -expected);
    EXPECT_EQ(orient3d(x[2], x[3], x[0], x[1]), expected);
    const Orientation o = orient3d_signed(x[0], x[1], x[2], x[3]);
    plain_wrong += predicates_detail::sign_of(o.value) != o.sign;
  }
  EXPECT_GT(coplanar, 15000);
  EXPECT_GT(plain_wrong, 1000);  // where the plain determinant alone would have erred
}

TEST(CollisionPredicates, Orient2dIsExactOnNearlyCollinearPoints) {
  std::mt19937_64 g(12);
  std::uniform_int_distribution<std::int64_t> coordinate(-(1 << 24), 1 << 24);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int trial = 0; trial < 20000; ++trial) {
    std::int64_t a[2], b[2], c[2];
    for (int k = 0; k < 2; ++k) {
      a[k] = coordinate(g);
      b[k] = coordinate(g);
    }
    const double s = u(g);
    for (int k = 0; k < 2; ++k) {
      c[k] = std::llround(a[k] + s * (b[k] - a[k])) + (trial % 3) - 1;
    }
    const Int128 det = Int128(b[0] - a[0]) * (c[1] - a[1]) - Int128(b[1] - a[1]) * (c[0] - a[0]);
    const double scale = std::ldexp(1.0, static_cast<int>(trial % 30) - 15);
    EXPECT_EQ(orient2d(a[0] * scale, a[1] * scale, b[0] * scale, b[1] * scale, c[0] * scale,
                       c[1] * scale),
              sign(det))
        << "trial " << trial;
  }
}

// ---- the spatial hash ----------------------------------------------------------------------

TEST(CollisionSpatialHash, CellsAreFloorsAndBucketsAreInRange) {
  SpatialHash h;
  h.configure(0.5, 7);
  EXPECT_EQ(h.cell_of(Vec3(0.0, 0.49, 0.5)), (Cell{0, 0, 1}));
  EXPECT_EQ(h.cell_of(Vec3(-0.25, -0.5, -1e-300)), (Cell{-1, -1, -1}));  // floor, not truncation
  EXPECT_EQ(h.cell_of(Vec3(-0.75, -1.0, -1.0000001)), (Cell{-2, -2, -3}));
  // Huge and non-finite coordinates are clamped, not overflowed.
  EXPECT_EQ(h.cell_of(Vec3(1e300, -1e300, std::nan(""))).x, 1 << 30);
  EXPECT_EQ(h.cell_of(Vec3(1e300, -1e300, std::nan(""))).y, -(1 << 30));
  EXPECT_EQ(h.cell_of(Vec3(1e300, -1e300, std::nan(""))).z, -(1 << 30));
  for (int x = -50; x <= 50; ++x) {
    for (int y = -50; y <= 50; ++y) {
      const Cell c{x, y, -x - y};
      const std::size_t b = h.bucket_of(c);
      EXPECT_LT(b, 7u);
      // The paper's formula in unsigned 32-bit arithmetic.
      const std::uint32_t expected = (static_cast<std::uint32_t>(x) * 73856093u) ^
                                     (static_cast<std::uint32_t>(y) * 19349663u) ^
                                     (static_cast<std::uint32_t>(-x - y) * 83492791u);
      EXPECT_EQ(b, expected % 7u);
    }
  }
}

TEST(CollisionSpatialHash, QueriesReturnTheTrueCellOnlyAndClearIsAStamp) {
  SpatialHash h;
  h.configure(1.0, 1);  // one bucket: every cell collides
  h.insert(Cell{0, 0, 0}, 1);
  h.insert(Cell{-1, 0, 0}, 2);
  h.insert(Cell{0, 0, 0}, 3);
  h.seal();
  std::vector<std::uint32_t> found;
  h.for_each_in_cell(Cell{0, 0, 0}, [&](std::uint32_t id, NoPayload) { found.push_back(id); });
  std::sort(found.begin(), found.end());
  EXPECT_EQ(found, (std::vector<std::uint32_t>{1, 3}));
  h.clear();
  h.seal();
  found.clear();
  h.for_each_in_cell(Cell{0, 0, 0}, [&](std::uint32_t id, NoPayload) { found.push_back(id); });
  EXPECT_TRUE(found.empty());
  EXPECT_EQ(next_prime(1), 2u);
  EXPECT_EQ(next_prime(8), 11u);
  EXPECT_EQ(next_prime(7919), 7919u);
}

TEST(CollisionSpatialHash, DenseLayoutEqualsTheHashAndBruteForce) {
  // Random points around the origin (negative cells too), some sets with far points (cells
  // clamped at +-2^30, a box of cells far beyond any table); cell sizes from small to large;
  // tables of 1 and 7 buckets, one bucket fewer than the box of occupied cells, exactly as
  // many, one more, and the default 2 x entries. The dense layout must be chosen exactly when
  // the box fits, and both layouts must return, for every cell of the box and around it, the
  // entries of that cell in insertion order (the brute-force list), also after a clear().
  std::mt19937 g(11);
  std::uniform_real_distribution<double> u(-2.0, 1.5);
  std::size_t dense_runs = 0, hashed_runs = 0;
  for (int set = 0; set < 4; ++set) {
    std::vector<Vec3> points(set == 0 ? 1 : 150);
    for (Vec3& p : points) p = Vec3(u(g), u(g), u(g));
    if (set == 3) {
      points[10] = Vec3::Constant(1e300);
      points[20] = Vec3(-1e300, 0.0, 0.0);
    }
    for (double l : {0.3, 1.0, 4.0}) {
      PointHash probe;
      probe.configure(l, 1);
      std::vector<Cell> cells;
      for (const Vec3& p : points) cells.push_back(probe.cell_of(p));
      CellRange box{cells[0], cells[0]};
      for (const Cell& c : cells) {
        box.lo = {std::min(box.lo.x, c.x), std::min(box.lo.y, c.y), std::min(box.lo.z, c.z)};
        box.hi = max_cell(box.hi, c);
      }
      const double occupied_box = box.count();
      std::vector<std::size_t> tables = {1, 7, next_prime(2 * points.size())};
      if (occupied_box < 1e6) {
        const auto b = static_cast<std::size_t>(occupied_box);
        for (std::size_t t : {b - 1, b, b + 1}) {
          if (t >= 1) tables.push_back(t);
        }
      }
      // The cells queried: the box grown by one (the whole box only when it is small).
      CellRange around{{box.lo.x - 1, box.lo.y - 1, box.lo.z - 1},
                       {box.hi.x + 1, box.hi.y + 1, box.hi.z + 1}};
      std::vector<Cell> queries;
      if (around.count() < 1e5) {
        around.for_each([&](const Cell& c) { queries.push_back(c); });
      } else {
        queries = cells;
        queries.push_back({0, 0, 0});
      }
      for (std::size_t table : tables) {
        for (bool allow_dense : {true, false}) {
          PointHash hash;
          hash.configure(l, table, allow_dense);
          for (int round = 0; round < 2; ++round) {  // the second after a clear()
            hash.clear();
            // Round 1 inserts every other point only: a smaller box, maybe another layout.
            std::vector<std::uint32_t> inserted;
            for (std::uint32_t i = 0; i < points.size(); ++i) {
              if (round == 1 && i % 2 == 1) continue;
              hash.insert(cells[i], i, {points[i].x(), points[i].y(), points[i].z(), 0});
              inserted.push_back(i);
            }
            hash.seal();
            CellRange inserted_box{cells[inserted[0]], cells[inserted[0]]};
            for (std::uint32_t i : inserted) {
              const Cell& c = cells[i];
              inserted_box.lo = {std::min(inserted_box.lo.x, c.x), std::min(inserted_box.lo.y, c.y),
                                 std::min(inserted_box.lo.z, c.z)};
              inserted_box.hi = max_cell(inserted_box.hi, c);
            }
            const std::string where = "set " + std::to_string(set) + ", l = " + std::to_string(l) +
                                      ", T = " + std::to_string(table) + ", round " +
                                      std::to_string(round);
            EXPECT_EQ(hash.dense(),
                      allow_dense && inserted_box.count() <= static_cast<double>(table))
                << where;
            (hash.dense() ? dense_runs : hashed_runs) += 1;
            for (const Cell& q : queries) {
              std::vector<std::uint32_t> expected, found;
              for (std::uint32_t i : inserted) {
                if (cells[i] == q) expected.push_back(i);
              }
              hash.for_each_in_cell(q, [&](std::uint32_t id, const PointPayload& p) {
                EXPECT_EQ(p.x, points[id].x()) << where;
                found.push_back(id);
              });
              EXPECT_EQ(found, expected) << where << ", cell " << q.x << " " << q.y << " " << q.z;
            }
          }
        }
      }
    }
  }
  EXPECT_GT(dense_runs, 20u);
  EXPECT_GT(hashed_runs, 20u);
}

// 300 random boxes in [-3, 3]^3, most small, every 50th up to 4 wide.
std::vector<Aabb> random_boxes(unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> centre(-3.0, 3.0), extent(0.0, 1.0);
  std::vector<Aabb> boxes;
  for (int i = 0; i < 300; ++i) {
    Aabb b;
    const Vec3 c(centre(g), centre(g), centre(g));
    const double e = i % 50 == 0 ? 4.0 * extent(g) : 0.3 * extent(g) * extent(g);
    b.extend(c - Vec3(e, 0.5 * e, 0.0));
    b.extend(c + Vec3(0.2 * e, e, 0.7 * e));
    boxes.push_back(b);
  }
  return boxes;
}

TEST(CollisionSpatialHash, BoxQueriesReportEachOverlappingBoxOnce) {
  // Random boxes of very different sizes (some oversized), cell sizes from tiny to huge,
  // tables of 1 and 7 buckets: every query must return exactly the overlapping boxes, once.
  const std::vector<Aabb> boxes = random_boxes(3);
  for (double l : {0.02, 0.1, 0.5, 3.0}) {
    for (std::size_t table : {1u, 7u, 101u}) {
      BoxHash hash;
      hash.configure(l, table);
      for (std::size_t i = 0; i < boxes.size(); ++i)
        hash.insert(static_cast<std::uint32_t>(i), boxes[i]);
      hash.seal();
      for (std::size_t q = 0; q < boxes.size(); q += 7) {
        std::vector<std::uint32_t> found;
        hash.query(boxes[q], [&](std::uint32_t id) { found.push_back(id); });
        std::sort(found.begin(), found.end());
        EXPECT_EQ(std::adjacent_find(found.begin(), found.end()), found.end()) << "duplicate";
        std::vector<std::uint32_t> expected;
        for (std::size_t i = 0; i < boxes.size(); ++i) {
          if (boxes[i].overlaps(boxes[q])) expected.push_back(static_cast<std::uint32_t>(i));
        }
        EXPECT_EQ(found, expected) << "l = " << l << ", T = " << table << ", query " << q;
      }
    }
  }
}

TEST(CollisionSpatialHash, BoxPairsReportEachOverlappingPairOnce) {
  // The tet-pair pass's hash: random boxes of very different sizes, boxes touching exactly on
  // cell boundaries (a lattice of unit cubes, corners shared), boxes far out (beyond 2^29
  // cells) and one NaN box; caps on the extent from below the typical box (most are checked
  // directly) to above all; tables of 1, 7 and 101 buckets. Every overlapping pair must come
  // exactly once, and a box's pairs one after another.
  std::vector<Aabb> boxes = random_boxes(5);
  for (int i = 0; i < 27; ++i) {
    Aabb b;
    const Vec3 lo(i % 3 - 1.0, (i / 3) % 3 - 1.0, i / 9 - 1.0);
    b.extend(lo);
    b.extend(lo + Vec3::Ones());
    boxes.push_back(b);
  }
  for (double far : {1e12, -1e12}) {
    Aabb b;
    b.extend(Vec3::Constant(far));
    b.extend(Vec3::Constant(far + 0.1));
    boxes.push_back(b);
    boxes.push_back(b);
  }
  Aabb nan_box;
  nan_box.lo = nan_box.hi = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  boxes.push_back(nan_box);
  std::set<std::pair<std::uint32_t, std::uint32_t>> expected;
  for (std::uint32_t i = 0; i < boxes.size(); ++i) {
    for (std::uint32_t j = i + 1; j < boxes.size(); ++j) {
      if (boxes[i].overlaps(boxes[j])) expected.insert({i, j});
    }
  }
  ASSERT_GT(expected.size(), 200u);  // 284: a real mix of pairs
  for (double cap : {0.05, 0.5, 1.0, 10.0}) {
    for (std::size_t table : {1u, 7u, 101u}) {
      BoxPairHash hash;
      hash.configure(table);
      for (int round = 0; round < 2; ++round) {  // the second after a clear
        hash.clear();
        for (std::uint32_t i = 0; i < boxes.size(); ++i) hash.insert(100 + i, boxes[i]);
        hash.seal(cap);
        std::vector<std::pair<std::uint32_t, std::uint32_t>> found;
        std::set<std::uint32_t> finished;
        std::uint32_t current = ~0u;
        hash.for_each_overlapping_pair([&](std::uint32_t k, std::uint32_t m) {
          EXPECT_NE(k, m);
          if (k != current) {
            EXPECT_TRUE(finished.insert(k).second) << "the pairs of " << k << " not together";
            current = k;
          }
          EXPECT_EQ(hash.items()[k].id, 100 + k);
          found.push_back({std::min(k, m), std::max(k, m)});
        });
        std::sort(found.begin(), found.end());
        EXPECT_EQ(std::adjacent_find(found.begin(), found.end()), found.end()) << "a pair twice";
        EXPECT_EQ(found, std::vector(expected.begin(), expected.end()))
            << "cap = " << cap << ", T = " << table;
      }
    }
  }
}

// ---- meshes ----------------------------------------------------------------------------------

TEST(CollisionMesh, BoxMeshTopologyMatchesItsCounts) {
  const TetMeshData m = box_tet_mesh({2, 3, 1}, Vec3(0, 0, 0), Vec3(2, 3, 1));
  const TetBody body(m);
  EXPECT_EQ(body.vertex_count(), 3u * 4u * 2u);
  EXPECT_EQ(body.tets().size(), 36u);
  // Unique edges: the grid lines along x (2 x 4 x 2), y (3 x 3 x 2), z (1 x 3 x 4), one
  // diagonal per grid square (xy 6 x 2, xz 2 x 4, yz 3 x 3) and one per cell (6).
  EXPECT_EQ(body.edges().size(), 16u + 18u + 12u + 12u + 8u + 9u + 6u);
  // The surface: 2 triangles per boundary square, outward, its area the box's.
  EXPECT_EQ(body.surface().size(), 2u * (2 * 6 + 2 * 2 + 2 * 3));
  Vec3 area_vector = Vec3::Zero();
  double area = 0.0;
  for (const auto& t : body.surface()) {
    const Vec3 a = vertex_position(m.x, t[0]);
    const Vec3 n = (vertex_position(m.x, t[1]) - a).cross(vertex_position(m.x, t[2]) - a);
    area_vector += n;
    area += 0.5 * n.norm();
    // Outward: the normal points away from the box centre.
    EXPECT_GT(n.dot(a - Vec3(1.0, 1.5, 0.5)), 0.0);
  }
  EXPECT_NEAR(area, 2.0 * (6 + 2 + 3), 1e-12);
  EXPECT_LT(area_vector.norm(), 1e-12);  // a closed surface
  // A vertex on a flat face has that face's normal exactly.
  const auto top_middle = static_cast<std::uint32_t>(1 + 3 * (1 + 4 * 1));  // (1, 1, 1)
  EXPECT_EQ(body.vertex_normal(m.x, top_middle), Vec3(0, 0, 1));
  EXPECT_THROW(TetBody(m.x, {{0, 1, 2, 2}}), std::invalid_argument);
  EXPECT_THROW(TetBody(m.x, {{0, 1, 2, 99}}), std::invalid_argument);
}

// A body with its own copy of positions.
struct Body {
  std::shared_ptr<const TetBody> topology;
  std::vector<double> x;

  explicit Body(const TetMeshData& m) : topology(std::make_shared<TetBody>(m)), x(m.x) {}
  BodyState state(bool self = false) const { return {topology.get(), x, self}; }
  void jitter(std::mt19937& g, double amplitude) {
    std::uniform_real_distribution<double> u(-amplitude, amplitude);
    for (double& c : x) c += u(g);
  }
  void translate(const Vec3& d) {
    for (std::size_t v = 0; v < x.size(); v += 3)
      for (int a = 0; a < 3; ++a) x[v + a] += d[a];
  }
};

Body box_body(const std::array<int, 3>& n, const Vec3& lo, const Vec3& hi,
              const CellMask& keep = {}) {
  return Body(box_tet_mesh(n, lo, hi, keep));
}

// ---- broad phase against brute force -------------------------------------------------------

using VertexTetPair = std::tuple<std::uint32_t, std::uint32_t, std::uint32_t, std::uint32_t>;

// Every (body_t, t, body_v, v) the narrow phase accepts, over all pairs, with the same
// exclusions as the detector.
std::set<VertexTetPair> brute_force_vertex_tet(std::span<const BodyState> bodies, SelfSkip skip) {
  std::set<VertexTetPair> accepted;
  for (std::uint32_t bt = 0; bt < bodies.size(); ++bt) {
    for (std::uint32_t t = 0; t < bodies[bt].body->tets().size(); ++t) {
      const Tet tet = tet_positions(bodies[bt], t);
      for (std::uint32_t bv = 0; bv < bodies.size(); ++bv) {
        if (bv == bt && !bodies[bt].self_collision) continue;
        for (std::uint32_t v = 0; v < bodies[bv].body->vertex_count(); ++v) {
          if (bv == bt && excluded_vertex_tet(*bodies[bt].body, skip, v, t)) continue;
          if (point_in_tet(vertex_position(bodies[bv].x, v), tet)) accepted.insert({bt, t, bv, v});
        }
      }
    }
  }
  return accepted;
}

std::set<TetPair> brute_force_tet_pairs(std::span<const BodyState> bodies, SelfSkip skip) {
  std::set<TetPair> accepted;
  for (std::uint32_t ba = 0; ba < bodies.size(); ++ba) {
    for (std::uint32_t ta = 0; ta < bodies[ba].body->tets().size(); ++ta) {
      for (std::uint32_t bb = ba; bb < bodies.size(); ++bb) {
        if (bb == ba && !bodies[ba].self_collision) continue;
        for (std::uint32_t tb = bb == ba ? ta + 1 : 0; tb < bodies[bb].body->tets().size(); ++tb) {
          if (bb == ba && excluded_tet_pair(*bodies[ba].body, skip, ta, tb)) continue;
          if (tets_intersect(tet_positions(bodies[ba], ta), tet_positions(bodies[bb], tb))) {
            accepted.insert({ba, ta, bb, tb});
          }
        }
      }
    }
  }
  return accepted;
}

struct Scene {
  std::string name;
  std::vector<Body> bodies;
  std::vector<bool> self;
  std::vector<BodyState> states() const {
    std::vector<BodyState> s;
    for (std::size_t b = 0; b < bodies.size(); ++b) s.push_back(bodies[b].state(self[b]));
    return s;
  }
};

std::vector<Scene> broad_phase_scenes() {
  std::mt19937 g(5);
  std::vector<Scene> scenes;
  {
    // Two offset, deformed boxes at negative coordinates, overlapping in a corner region.
    Scene s{"two boxes", {}, {false, false}};
    s.bodies.push_back(box_body({4, 4, 4}, Vec3(-4.1, -3.3, -2.7), Vec3(-2.1, -1.3, -0.7)));
    s.bodies.push_back(box_body({4, 3, 5}, Vec3(-3.0, -2.2, -1.9), Vec3(-1.0, -0.7, 0.6)));
    s.bodies[0].jitter(g, 0.1);
    s.bodies[1].jitter(g, 0.1);
    scenes.push_back(std::move(s));
  }
  {
    // One body crumpled by displacements of about its edge length: it intersects itself
    // (and inverts tets); with a second body crossing the origin.
    Scene s{"self", {}, {true, true}};
    s.bodies.push_back(box_body({5, 4, 3}, Vec3(-1.2, -0.9, -0.6), Vec3(1.3, 1.1, 0.9)));
    s.bodies.push_back(box_body({2, 2, 6}, Vec3(-0.4, -0.3, -1.8), Vec3(0.5, 0.6, 1.2)));
    s.bodies[0].jitter(g, 0.45);
    s.bodies[1].jitter(g, 0.2);
    scenes.push_back(std::move(s));
  }
  return scenes;
}

TEST(CollisionBroadPhase, EqualsBruteForceOverTableAndCellSizes) {
  for (const Scene& scene : broad_phase_scenes()) {
    const std::vector<BodyState> bodies = scene.states();
    double length = 0.0, edges = 0.0;
    std::size_t vertices = 0;
    for (const BodyState& b : bodies) {
      length += b.body->mean_rest_edge_length() * b.body->edges().size();
      edges += b.body->edges().size();
      vertices += b.body->vertex_count();
    }
    const double mean_edge = length / edges;
    for (SelfSkip skip : {SelfSkip::one_ring, SelfSkip::own_vertices}) {
      const std::set<VertexTetPair> expected = brute_force_vertex_tet(bodies, skip);
      const std::set<TetPair> expected_pairs = brute_force_tet_pairs(bodies, skip);
      ASSERT_GT(expected.size(), 20u) << scene.name;
      ASSERT_GT(expected_pairs.size(), 50u) << scene.name;
      for (std::size_t table :
           {std::size_t{1}, std::size_t{7}, std::size_t{97}, next_prime(2 * vertices)}) {
        for (double factor : {0.25, 0.5, 1.0, 2.0, 4.0}) {
          const std::string where = scene.name + ", T = " + std::to_string(table) +
                                    ", l = " + std::to_string(factor) + " x mean edge";
          CollisionDetector detector({factor * mean_edge, table, skip, table > 7 || factor >= 2.0});
          std::vector<VertexTetPair> candidates;
          detector.for_each_vertex_tet_candidate(
              bodies, [&](std::uint32_t bt, std::uint32_t t, const Tet&, std::uint32_t bv,
                          std::uint32_t v, const Vec3&) {
                candidates.push_back({bt, t, bv, v});
              });
          std::sort(candidates.begin(), candidates.end());
          EXPECT_EQ(std::adjacent_find(candidates.begin(), candidates.end()), candidates.end())
              << "a candidate twice: " << where;
          EXPECT_TRUE(
              std::includes(candidates.begin(), candidates.end(), expected.begin(), expected.end()))
              << "a penetrating pair missed: " << where;
          // The tet boxes with 1 or 7 buckets only at large cells: there every lookup walks
          // all stored box entries (about 50 per tet at small cells), which is quadratic and
          // takes minutes; the true-cell check that makes any table exact is the same code
          // as for the vertices, run above at every size, and BoxHash's own test covers 1
          // and 7 buckets with small cells on fewer boxes.
          const bool tet_pairs = table > 7 || factor >= 2.0;
          std::vector<TetPair> pair_candidates;
          if (tet_pairs) {
            detector.for_each_tet_pair_candidate(bodies, [&](std::uint32_t ba, std::uint32_t ta,
                                                             std::uint32_t bb, std::uint32_t tb) {
              pair_candidates.push_back({ba, ta, bb, tb});
            });
            std::sort(pair_candidates.begin(), pair_candidates.end());
            EXPECT_EQ(std::adjacent_find(pair_candidates.begin(), pair_candidates.end()),
                      pair_candidates.end())
                << "a tet pair twice: " << where;
            EXPECT_TRUE(std::includes(pair_candidates.begin(), pair_candidates.end(),
                                      expected_pairs.begin(), expected_pairs.end()))
                << "an intersecting tet pair missed: " << where;
          }

          // The detector's answer: the brute-force hits, one contact per (vertex, body) with
          // the smallest tet, and the brute-force tet pairs.
          detector.detect(bodies);
          std::map<std::tuple<std::uint32_t, std::uint32_t, std::uint32_t>, std::uint32_t> first;
          for (const auto& [bt, t, bv, v] : expected) {
            auto [it, inserted] = first.insert({{bv, bt, v}, t});
            if (!inserted) it->second = std::min(it->second, t);
          }
          ASSERT_EQ(detector.point_contacts().size(), first.size()) << where;
          auto it = first.begin();
          for (const PointContact& c : detector.point_contacts()) {
            EXPECT_EQ(std::make_tuple(c.body_p, c.body_q, c.vertex), it->first) << where;
            EXPECT_EQ(c.tet, it->second) << where;
            ++it;
          }
          EXPECT_EQ(detector.counters().vertex_tests, candidates.size()) << where;
          EXPECT_GE(detector.counters().vertex_candidates, candidates.size()) << where;
          EXPECT_EQ(detector.counters().vertex_hits, expected.size()) << where;
          if (tet_pairs) {
            EXPECT_EQ(detector.counters().tet_candidates, pair_candidates.size()) << where;
            EXPECT_GE(detector.counters().tet_exact_tests, expected_pairs.size()) << where;
            EXPECT_LE(detector.counters().tet_exact_tests, pair_candidates.size()) << where;
            EXPECT_EQ(std::vector<TetPair>(expected_pairs.begin(), expected_pairs.end()),
                      detector.tet_pairs())
                << where;
          }
        }
      }
    }
  }
}

TEST(CollisionBroadPhase, CandidatesAreExactlyTheBoxHitsNotExcluded) {
  // Not only a superset of the hits: the tet-pair candidates are exactly the pairs of tets
  // whose boxes overlap, less a self-colliding body's excluded pairs (excluded_tet_pair), and
  // the vertex candidates exactly the (vertex, tet) pairs in the tet's box, less the excluded
  // ones; checked against all pairs, both skip rules, both layouts. The scenes: a crumpled
  // body testing itself and a body that does not (its own pairs never candidates), and two
  // bodies that test themselves.
  std::size_t excluded = 0, own_kept = 0;  // overlapping own pairs dropped and kept
  for (const Scene& scene : broad_phase_scenes()) {
    for (std::size_t flip = 0; flip < 2; ++flip) {
      Scene s = scene;
      if (flip == 1) s.self[1] = !s.self[1];
      const std::vector<BodyState> bodies = s.states();
      for (SelfSkip skip : {SelfSkip::one_ring, SelfSkip::own_vertices}) {
        std::set<TetPair> expected_pairs;
        std::set<VertexTetPair> expected_vertices;
        for (std::uint32_t ba = 0; ba < bodies.size(); ++ba) {
          for (std::uint32_t ta = 0; ta < bodies[ba].body->tets().size(); ++ta) {
            const Aabb box = box_of(tet_positions(bodies[ba], ta));
            for (std::uint32_t bb = 0; bb < bodies.size(); ++bb) {
              const bool own = bb == ba;
              if (own && !bodies[ba].self_collision) continue;
              for (std::uint32_t tb = own ? ta + 1 : 0;
                   bb >= ba && tb < bodies[bb].body->tets().size(); ++tb) {
                if (!box.overlaps(box_of(tet_positions(bodies[bb], tb)))) continue;
                if (own && excluded_tet_pair(*bodies[ba].body, skip, ta, tb)) {
                  ++excluded;
                  continue;
                }
                expected_pairs.insert({ba, ta, bb, tb});
              }
              for (std::uint32_t v = 0; v < bodies[bb].body->vertex_count(); ++v) {
                if (own && excluded_vertex_tet(*bodies[ba].body, skip, v, ta)) continue;
                if (box.contains(vertex_position(bodies[bb].x, v)))
                  expected_vertices.insert({ba, ta, bb, v});
              }
            }
          }
        }
        for (bool dense : {true, false}) {
          const std::string where = s.name + (flip ? ", self flipped" : "") +
                                    (skip == SelfSkip::one_ring ? ", one ring" : ", own vertices") +
                                    (dense ? ", dense" : ", hashed");
          CollisionDetector detector({.self_skip = skip, .dense_cells = dense});
          std::set<TetPair> pairs;
          std::size_t visits = 0;
          detector.for_each_tet_pair_candidate(
              bodies, [&](std::uint32_t ba, std::uint32_t ta, std::uint32_t bb, std::uint32_t tb) {
                pairs.insert({ba, ta, bb, tb});
                ++visits;
              });
          EXPECT_EQ(visits, pairs.size()) << "a pair twice: " << where;
          EXPECT_EQ(pairs, expected_pairs) << where;
          std::set<VertexTetPair> vertices;
          detector.for_each_vertex_tet_candidate(
              bodies, [&](std::uint32_t bt, std::uint32_t t, const Tet&, std::uint32_t bv,
                          std::uint32_t v, const Vec3&) {
                vertices.insert({bt, t, bv, v});
              });
          EXPECT_EQ(vertices, expected_vertices) << where;
        }
        own_kept += std::count_if(expected_pairs.begin(), expected_pairs.end(),
                                  [](const TetPair& p) { return p.body_a == p.body_b; });
      }
    }
  }
  // The rule drops pairs and keeps some of one body: neither part is vacuous.
  EXPECT_GT(excluded, 100u);
  EXPECT_GT(own_kept, 10u);
}

TEST(CollisionBroadPhase, DenseAndHashedLayoutsVisitTheSameCandidatesInTheSameOrder) {
  // The dense layout changes where a cell's entries lie, not which or in what order: both
  // broad phases must visit the same (vertex, tet) and tet-pair candidates in the same order,
  // and detect() must give the same contacts, tet pairs and counters.
  std::size_t dense_cases = 0, hashed_cases = 0;
  for (const Scene& scene : broad_phase_scenes()) {
    const std::vector<BodyState> bodies = scene.states();
    std::size_t vertices = 0;
    for (const BodyState& b : bodies) vertices += b.body->vertex_count();
    for (std::size_t table : {std::size_t{7}, std::size_t{97}, next_prime(2 * vertices)}) {
      for (double l : {0.1, 0.4, 1.6}) {
        const std::string where =
            scene.name + ", T = " + std::to_string(table) + ", l = " + std::to_string(l);
        struct Run {
          std::vector<std::array<std::uint32_t, 4>> vertex_visits, pair_visits;
          std::size_t found = 0;
          bool dense = false, pairs_dense = false;
        };
        const auto run = [&](CollisionDetector& detector) {
          Run r;
          r.found = detector.for_each_vertex_tet_candidate(
              bodies, [&](std::uint32_t bt, std::uint32_t t, const Tet&, std::uint32_t bv,
                          std::uint32_t v, const Vec3&) {
                r.vertex_visits.push_back({bt, t, bv, v});
              });
          r.dense = detector.dense();
          detector.for_each_tet_pair_candidate(
              bodies, [&](std::uint32_t ba, std::uint32_t ta, std::uint32_t bb, std::uint32_t tb) {
                r.pair_visits.push_back({ba, ta, bb, tb});
              });
          r.pairs_dense = detector.tet_pairs_dense();
          detector.detect(bodies);
          return r;
        };
        CollisionDetector dense({.cell_size = l, .table_size = table, .tet_pairs = true});
        CollisionDetector hashed(
            {.cell_size = l, .table_size = table, .tet_pairs = true, .dense_cells = false});
        const Run a = run(dense), b = run(hashed);
        EXPECT_FALSE(b.dense || b.pairs_dense) << where;
        dense_cases += a.dense + a.pairs_dense;
        hashed_cases += !a.dense + !a.pairs_dense;
        ASSERT_GT(a.vertex_visits.size() + a.pair_visits.size(), 0u) << where;
        EXPECT_EQ(a.vertex_visits, b.vertex_visits) << where;
        EXPECT_EQ(a.pair_visits, b.pair_visits) << where;
        EXPECT_EQ(a.found, b.found) << where;
        const DetectionCounters& ca = dense.counters();
        const DetectionCounters& cb = hashed.counters();
        EXPECT_EQ(
            std::tie(ca.vertex_candidates, ca.vertex_tests, ca.vertex_hits, ca.penetrating_points,
                     ca.tet_candidates, ca.tet_exact_tests, ca.intersecting_tet_pairs),
            std::tie(cb.vertex_candidates, cb.vertex_tests, cb.vertex_hits, cb.penetrating_points,
                     cb.tet_candidates, cb.tet_exact_tests, cb.intersecting_tet_pairs))
            << where;
        ASSERT_EQ(dense.point_contacts().size(), hashed.point_contacts().size()) << where;
        for (std::size_t i = 0; i < dense.point_contacts().size(); ++i) {
          const PointContact& p = dense.point_contacts()[i];
          const PointContact& q = hashed.point_contacts()[i];
          EXPECT_EQ(std::tie(p.body_p, p.vertex, p.body_q, p.tet, p.weights),
                    std::tie(q.body_p, q.vertex, q.body_q, q.tet, q.weights))
              << where;
        }
        EXPECT_EQ(dense.tet_pairs(), hashed.tet_pairs()) << where;
      }
    }
  }
  // Both layouts ran in the dense detector (the box of cells fits some tables, not others).
  EXPECT_GT(dense_cases, 3u);
  EXPECT_GT(hashed_cases, 3u);
}

// ---- narrow phase ----------------------------------------------------------------------------

TEST(CollisionNarrowPhase, BarycentricWeightsReproduceThePoint) {
  std::mt19937 g(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0), w(0.0, 1.0);
  int inside = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Tet t;
    for (Vec3& v : t) v = Vec3(u(g), u(g), u(g));
    if (trial % 2) std::swap(t[0], t[1]);  // both orientations
    std::array<double, 4> b = {w(g), w(g), w(g), w(g)};
    const double sum = b[0] + b[1] + b[2] + b[3];
    Vec3 p = Vec3::Zero();
    for (int i = 0; i < 4; ++i) p += b[i] / sum * t[i];
    std::array<double, 4> found;
    if (!point_in_tet(p, t, &found)) continue;  // only a point rounded out of a sliver
    ++inside;
    Vec3 q = Vec3::Zero();
    double total = 0.0;
    for (int i = 0; i < 4; ++i) {
      EXPECT_GE(found[i], 0.0);
      q += found[i] * t[i];
      total += found[i];
    }
    EXPECT_NEAR(total, 1.0, 8 * kEps);
    // The weights are ratios of volumes: their error grows with the tet's conditioning.
    const double volume = std::abs((t[1] - t[0]).cross(t[2] - t[0]).dot(t[3] - t[0]));
    EXPECT_LT((q - p).norm(), 1e3 * kEps / std::max(volume, 1e-3)) << trial;
    // A point past a face is outside.
    EXPECT_FALSE(point_in_tet(t[0] + 1.001 * (t[0] - p), t));
  }
  EXPECT_GT(inside, 1900);
  // The closed tet: its vertices, edges and faces are inside; a flat tet holds nothing.
  const Tet unit = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  for (const Vec3& v : unit) EXPECT_TRUE(point_in_tet(v, unit));
  EXPECT_TRUE(point_in_tet(Vec3(0.5, 0.5, 0), unit));
  EXPECT_TRUE(point_in_tet(Vec3(1.0 / 3, 1.0 / 3, 1.0 / 3), unit));
  EXPECT_FALSE(point_in_tet(Vec3(0.5, 0.5, 1e-300), unit));
  EXPECT_FALSE(point_in_tet(Vec3(0.1, 0.1, 0.0),
                            {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0)}));
}

TEST(CollisionNarrowPhase, TetTetOnHandMadeConfigurations) {
  const Tet a = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  const auto moved = [](const Tet& t, const Vec3& d) {
    Tet r = t;
    for (Vec3& v : r) v += d;
    return r;
  };
  EXPECT_TRUE(tets_intersect(a, a));
  EXPECT_TRUE(tets_intersect(a, moved(a, Vec3(1, 0, 0))));  // touching at a vertex
  EXPECT_FALSE(tets_intersect(a, moved(a, Vec3(1 + 1e-15, 0, 0))));
  // Sharing the face x + y + z = 1 from the other side: touching along a triangle.
  const Tet b = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, 1, 1)};
  EXPECT_TRUE(tets_intersect(a, b));
  EXPECT_FALSE(tets_intersect(a, moved(b, Vec3(1e-16, 1e-16, 1e-16))));
  // Edge through edge (a star): the edge (0.2, 0.2, -1)-(0.2, 0.2, 2) pierces a's bottom.
  const Tet needle = {Vec3(0.2, 0.2, -1), Vec3(0.2, 0.2, 2), Vec3(5, 5, 0.5), Vec3(5.1, 5, 0.6)};
  EXPECT_TRUE(tets_intersect(a, needle));
  // A flat tet (zero volume) lying in a's face z = 0.
  const Tet flat = {Vec3(0.1, 0.1, 0), Vec3(0.3, 0.1, 0), Vec3(0.1, 0.3, 0), Vec3(0.2, 0.2, 0)};
  EXPECT_TRUE(tets_intersect(a, flat));
  EXPECT_TRUE(tets_intersect(flat, a));
  EXPECT_FALSE(tets_intersect(a, moved(flat, Vec3(0, 0, -1e-12))));
  EXPECT_TRUE(tets_intersect(flat, flat));
}

// The exact test on the per-tet data: the face signs' bound decides the clear signs and the
// exact orient3d the ones at round-off, and the answers are the plain test's.
TEST(CollisionNarrowPhase, TetTetOnPerTetDataFallsBackOnlyAtRoundOff) {
  const Tet b = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  const auto with_vertex = [](Vec3 p) {
    return Tet{p, p + Vec3(0.3, 0.4, 0.5), p + Vec3(0.5, 0.1, 0.4), p + Vec3(0.2, 0.6, 0.1)};
  };
  const auto run = [&](const Tet& a, TetTestStats& stats) {
    const bool found = tets_intersect_exact(tet_shape(a), tet_shape(b), &stats);
    EXPECT_EQ(found, tets_intersect(a, b));
    return found;
  };
  // Far inside or far outside b's slanted face x + y + z = 1: every sign clear, no fallback.
  TetTestStats clear;
  EXPECT_TRUE(run(with_vertex(Vec3(0.1, 0.1, 0.1)), clear));
  EXPECT_FALSE(run(with_vertex(Vec3(0.6, 0.6, 0.6)), clear));
  EXPECT_EQ(clear.face_sign_fallbacks, 0);
  // A vertex on that face up to round-off (0.1 + 0.2 + 0.7 in doubles is 1 only after
  // rounding; the exact sign decides which side it is on): the bound cannot certify it.
  for (const Vec3& p : {Vec3(0.1, 0.2, 0.7), Vec3(std::nextafter(0.1, 1.0), 0.2, 0.7),
                        Vec3(std::nextafter(0.1, 0.0), 0.2, 0.7)}) {
    TetTestStats at_round_off;
    run(with_vertex(p), at_round_off);
    EXPECT_GT(at_round_off.face_sign_fallbacks, 0) << p.transpose();
  }
  // b against itself: every face shared, touching everywhere.
  TetTestStats shared;
  EXPECT_TRUE(run(b, shared));
}

// ---- response --------------------------------------------------------------------------------

struct Contact {
  std::vector<Body> bodies;
  std::vector<bool> self;
  CollisionDetector detector;
  PenaltyResponse response;

  Contact(std::vector<Body> b, ResponseMethod method, double k = 100.0, DetectionSettings d = {})
      : bodies(std::move(b)), self(bodies.size(), false), detector(d), response({method, k}) {}
  std::vector<BodyState> states() const {
    std::vector<BodyState> s;
    for (std::size_t b = 0; b < bodies.size(); ++b) s.push_back(bodies[b].state(self[b]));
    return s;
  }
  void run() {
    const auto s = states();
    detector.detect(s);
    response.compute(s, detector);
  }
  const ContactForce* find(std::uint32_t body, std::uint32_t vertex) const {
    for (const ContactForce& c : response.contacts()) {
      if (c.body_p == body && c.vertex == vertex) return &c;
    }
    return nullptr;
  }
};

// A rotation about a generic axis, to take planar contacts off the coordinate planes.
Eigen::Matrix3d generic_rotation() {
  return Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
}

void rotate(Body& b, const Eigen::Matrix3d& r) {
  for (std::size_t v = 0; v < b.x.size(); v += 3) {
    const Vec3 p = r * Vec3(b.x[v], b.x[v + 1], b.x[v + 2]);
    for (int a = 0; a < 3; ++a) b.x[v + a] = p[a];
  }
}

TEST(CollisionResponse, ConsistentDepthIsExactOnAPlanarContact) {
  // Q = [0, 6]^2 x [0, 2] (top face z = 2); P = [2, 4]^2 x [1.7, 2.7] with layers every 0.25:
  // its layers z = 1.7 and 1.95 are inside, at depths 0.3 and 0.05. Also with the whole scene
  // rotated, so that the plane is not a coordinate plane. (Q's top vertices inside P are
  // contacts too, answered against P's surface; only P's are checked here.)
  for (bool rotated : {false, true}) {
    std::vector<Body> bodies;
    bodies.push_back(box_body({6, 6, 2}, Vec3(0, 0, 0), Vec3(6, 6, 2)));
    bodies.push_back(box_body({2, 2, 4}, Vec3(2, 2, 1.7), Vec3(4, 4, 2.7)));
    const Eigen::Matrix3d r = rotated ? generic_rotation() : Eigen::Matrix3d::Identity();
    for (Body& b : bodies) rotate(b, r);
    const Vec3 normal = r * Vec3(0, 0, 1);
    for (ResponseMethod method : {ResponseMethod::consistent, ResponseMethod::naive}) {
      Contact c(bodies, method);
      c.run();
      std::size_t points = 0, border = 0;
      for (const ContactForce& f : c.response.contacts()) {
        if (f.body_p != 1) continue;
        ++points;
        border += f.border;
        ASSERT_TRUE(f.resolved);
        const Vec3 p = vertex_position(c.bodies[1].x, f.vertex);
        const double expected = 2.0 - (r.transpose() * p).z();
        // Coordinates are at most 6.5: a few dozen roundings of that size.
        EXPECT_NEAR(f.depth, expected, 64 * kEps * 6.5) << "vertex " << f.vertex;
        EXPECT_NEAR((f.direction - normal).norm(), 0.0, 64 * kEps);
        EXPECT_NEAR(f.depth, std::abs(expected - 0.05) < 1e-9 ? 0.05 : 0.3, 1e-12);
        if (method == ResponseMethod::consistent) {
          EXPECT_EQ(f.border, expected < 0.1);
        }
      }
      EXPECT_EQ(points, 18u);
      EXPECT_EQ(border, method == ResponseMethod::consistent ? 9u : 0u);
    }
  }
}

TEST(CollisionResponse, NaiveFlipsOnAThinSlabAndConsistentDoesNot) {
  // The slab Q = [-4, 4]^2 x [0, 0.2]; P's bottom at z = 0.2 - delta. The naive force follows
  // the nearest face: up while delta < 0.1 (the midplane), down past it, pushing P through.
  // The consistent one propagates from where P entered: up, with depth delta, throughout.
  for (double delta = 0.01; delta < 0.2; delta += 0.02) {
    std::vector<Body> bodies;
    bodies.push_back(box_body({8, 8, 1}, Vec3(-4, -4, 0), Vec3(4, 4, 0.2)));
    bodies.push_back(box_body({2, 2, 1}, Vec3(-1, -1, 0.2 - delta), Vec3(1, 1, 1.2 - delta)));
    for (ResponseMethod method : {ResponseMethod::naive, ResponseMethod::consistent}) {
      Contact c(bodies, method);
      c.run();
      std::size_t points = 0;
      for (const ContactForce& f : c.response.contacts()) {
        if (f.body_p != 1) continue;  // P's points in the slab
        ++points;
        ASSERT_TRUE(f.resolved);
        if (method == ResponseMethod::consistent || delta < 0.1) {
          EXPECT_NEAR(f.direction.z(), 1.0, 1e-14) << "delta " << delta;
          EXPECT_NEAR(f.depth, delta, 1e-14) << "delta " << delta;
        } else {
          EXPECT_NEAR(f.direction.z(), -1.0, 1e-14) << "delta " << delta;
          EXPECT_NEAR(f.depth, 0.2 - delta, 1e-14) << "delta " << delta;
        }
      }
      EXPECT_EQ(points, 9u) << delta;
    }
  }
}

TEST(CollisionResponse, ForcesConserveMomentumToRoundOff) {
  // Three deformed bodies crossing each other (and one of them itself), both methods: the
  // forces of every contact sum to zero.
  std::mt19937 g(21);
  std::vector<Body> bodies;
  bodies.push_back(box_body({4, 4, 3}, Vec3(-1, -1, -0.5), Vec3(1, 1, 0.5)));
  bodies.push_back(box_body({3, 3, 3}, Vec3(-0.3, -0.4, 0.1), Vec3(0.9, 0.8, 1.3)));
  bodies.push_back(box_body({2, 5, 2}, Vec3(-0.8, -1.5, -0.9), Vec3(-0.1, 1.4, 0.2)));
  for (Body& b : bodies) b.jitter(g, 0.06);
  for (ResponseMethod method : {ResponseMethod::naive, ResponseMethod::consistent}) {
    Contact c(bodies, method, 1e4);
    c.self[0] = true;
    c.bodies[0].jitter(g, 0.3);
    c.run();
    ASSERT_GT(c.response.counters().penetrating_points, 30u);
    std::vector<std::vector<double>> f;
    for (const Body& b : c.bodies) f.emplace_back(b.x.size(), 0.0);
    std::vector<std::span<double>> spans(f.begin(), f.end());
    c.response.add_forces(spans);
    Eigen::Matrix<long double, 3, 1> momentum = Eigen::Matrix<long double, 3, 1>::Zero();
    double magnitude = 0.0;
    for (const ContactForce& k : c.response.contacts()) magnitude += k.force.norm();
    ASSERT_GT(magnitude, 0.0);
    for (std::size_t b = 0; b < f.size(); ++b) {
      for (std::uint32_t v = 0; v < f[b].size() / 3; ++v) {
        const Vec3 fv(f[b][3 * v], f[b][3 * v + 1], f[b][3 * v + 2]);
        momentum += fv.cast<long double>();
      }
    }
    // Per contact: the weights sum to 1 within 4 eps, each share and each += rounds once.
    EXPECT_LT(static_cast<double>(momentum.norm()), 16 * kEps * magnitude);
  }
}

TEST(CollisionResponse, APointInAnInvertedTetOfQIsNotInsideQ) {
  // Q is one tet, its apex pushed through its base: inverted, its region now has winding
  // number -1 with respect to Q's surface (outside Q). P is a cube whose corner (0.2, 0.2,
  // -0.3) lies in that region, every other vertex outside the tet. The detector tests the
  // closed tet whatever its orientation, so the corner is a contact; the response counts it
  // as in an inverted tet and gives it no force, with either method (the consistent method
  // found a crossing of the corner's edges with Q's folded surface and pushed the corner
  // with that crossing's depth). The control: the same corner in the uninverted tet (apex up,
  // the cube lifted by 0.6) is inside, resolved, pushed with a positive depth.
  for (bool inverted : {true, false}) {
    TetMeshData q{{0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}, {{0, 1, 2, 3}}};
    std::vector<Body> bodies;
    bodies.push_back(Body(q));
    if (inverted) {
      bodies[0].x[9] = 0.25, bodies[0].x[10] = 0.25, bodies[0].x[11] = -1.0;
    }
    const double z0 = inverted ? -0.3 : 0.3;
    bodies.push_back(box_body({1, 1, 1}, Vec3(0.2, 0.2, z0), Vec3(1.2, 1.2, z0 + 1.0)));
    for (ResponseMethod method : {ResponseMethod::naive, ResponseMethod::consistent}) {
      Contact c(bodies, method);
      c.run();
      ASSERT_EQ(c.response.contacts().size(), 1u);
      const ContactForce& f = c.response.contacts()[0];
      EXPECT_EQ(f.body_p, 1u);
      EXPECT_EQ(vertex_position(c.bodies[1].x, f.vertex), Vec3(0.2, 0.2, z0));
      EXPECT_EQ(f.inverted, inverted);
      EXPECT_EQ(c.response.counters().inverted_tet_points, inverted ? 1u : 0u);
      EXPECT_EQ(c.response.counters().unreached_points, 0u);
      if (inverted) {
        EXPECT_FALSE(f.resolved);
        EXPECT_EQ(f.force, Vec3::Zero());
        std::vector<std::vector<double>> forces;
        for (const Body& b : c.bodies) forces.emplace_back(b.x.size(), 0.0);
        std::vector<std::span<double>> spans(forces.begin(), forces.end());
        c.response.add_forces(spans);
        for (const auto& fb : forces)
          for (double v : fb) EXPECT_EQ(v, 0.0);
        EXPECT_EQ(c.response.linearization(f).k_projector, Mat3::Zero());
      } else {
        EXPECT_TRUE(f.resolved);
        EXPECT_GT(f.depth, 0.0);
        EXPECT_GT(f.force.norm(), 0.0);
      }
    }
  }
}

TEST(CollisionResponse, APointInAPositiveTetAndAnInvertedOneIsNotInsideQForConsistent) {
  // Q folded over itself: the unit tet A = {0, 1, 2, 3} and a tet B = {0, 2, 1, 4} below
  // their shared base at rest (apex (0.15, 0.25, -0.9)), its apex then pushed through the base
  // to (0.15, 0.25, 0.9), outside P: B inverted, overlapping A. The corner (0.2, 0.2,
  // 0.1) of the cube P lies in both: winding +1 - 1 = 0, outside Q's surface, so the consistent
  // response gives it no force (as the U's arms fold tets on impact; it pushed such points with
  // the depth of far crossings). The control, Q = A alone: winding 1, pushed. The naive
  // response keeps its rule, the reported tet's orientation: A, positive, pushed in both.
  for (bool folded : {true, false}) {
    TetMeshData q{{0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0.15, 0.25, -0.9}, {{0, 1, 2, 3}}};
    if (folded) q.tets.push_back({0, 2, 1, 4});
    std::vector<Body> bodies;
    bodies.push_back(Body(q));
    bodies[0].x[14] = 0.9;
    bodies.push_back(box_body({1, 1, 1}, Vec3(0.2, 0.2, 0.1), Vec3(1.2, 1.2, 1.1)));
    for (ResponseMethod method : {ResponseMethod::naive, ResponseMethod::consistent}) {
      Contact c(bodies, method);
      c.run();
      ASSERT_EQ(c.detector.point_contacts().size(), 1u);
      const PointContact& p = c.detector.point_contacts()[0];
      EXPECT_EQ(p.winding, folded ? 0 : 1);
      EXPECT_EQ(p.tet, 0u);  // the smallest index
      const ContactForce& f = c.response.contacts()[0];
      EXPECT_EQ(vertex_position(c.bodies[1].x, f.vertex), Vec3(0.2, 0.2, 0.1));
      const bool outside = folded && method == ResponseMethod::consistent;
      EXPECT_EQ(f.inverted, outside);
      EXPECT_EQ(f.resolved, !outside);
      EXPECT_EQ(c.response.counters().inverted_tet_points, outside ? 1u : 0u);
      if (outside) {
        EXPECT_EQ(f.force, Vec3::Zero());
      } else {
        EXPECT_GT(f.depth, 0.0);
        EXPECT_GT(f.force.norm(), 0.0);
      }
    }
  }
}

TEST(CollisionCounters, DetectionMatchesAHandCount) {
  // Q = the unit cube (6 tets), P = [0.25, 0.75]^2 x [0.8, 1.3] (6 tets), one cell of size
  // 10 for everything, a 7-bucket table.
  //   hashed vertices: P's bottom four (inside Q's box; none of Q's is inside P's box);
  //   querying tets: all 12 (every Kuhn tet's box is its cube, which overlaps the other body);
  //   candidates: Q's 6 tets x P's 4 bottom vertices = 24 (P's own tets skip P's vertices);
  //   tests: 24 (all inside the box [0, 1]^3);
  //   hits: the tet {z >= x >= y} and {z >= y >= x} hold the vertices (0.25, 0.25, 0.8) and
  //     (0.75, 0.75, 0.8) both (x = y, their shared face), (0.75, 0.25) and (0.25, 0.75) one
  //     each: 6 hits, 4 penetrating points;
  //   tet candidates: 6 x 6 = 36; intersecting: P meets only Q's tets with z largest (those
  //     two), and each of P's six tets holds P's corner (0.25, 0.25, 0.8), in both: 12.
  std::vector<Body> bodies;
  bodies.push_back(box_body({1, 1, 1}, Vec3(0, 0, 0), Vec3(1, 1, 1)));
  bodies.push_back(box_body({1, 1, 1}, Vec3(0.25, 0.25, 0.8), Vec3(0.75, 0.75, 1.3)));
  Contact c(bodies, ResponseMethod::consistent, 100.0, {10.0, 7, SelfSkip::one_ring, true});
  c.run();
  const DetectionCounters& d = c.detector.counters();
  EXPECT_EQ(d.vertex_candidates, 24u);
  EXPECT_EQ(d.vertex_tests, 24u);
  EXPECT_EQ(d.vertex_hits, 6u);
  EXPECT_EQ(d.penetrating_points, 4u);
  EXPECT_EQ(d.tet_candidates, 36u);
  EXPECT_EQ(d.intersecting_tet_pairs, 12u);
  // The filter passes every intersecting pair on to the exact test.
  EXPECT_GE(d.tet_exact_tests, d.intersecting_tet_pairs);
  EXPECT_LE(d.tet_exact_tests, d.tet_candidates);
  EXPECT_GT(d.seconds, 0.0);
  for (const PointContact& p : c.detector.point_contacts()) {
    EXPECT_EQ(p.body_p, 1u);
    EXPECT_EQ(p.body_q, 0u);
  }
}

TEST(CollisionCounters, ResponseMatchesAHandCount) {
  // Q = [-1, 2]^2 x [0, 1] (3 x 3 x 1 cells), so that the crossings lie in triangles whose
  // vertices are inside its flat top face; P = [0.25, 0.75]^2 columns of one cell each.
  struct Case {
    const char* name;
    double bottom;  // P's bottom z
    int layers;     // cells of P in z, each 0.5 high
    std::size_t penetrating, edges, border, propagated, unreached;
    double max_depth;
  };
  // One cell pressed 0.2 deep: its 4 bottom vertices penetrate; the edges from them to the
  // top four are the 4 vertical ones, the 4 side diagonals and the body diagonal: 9.
  // Two cells, bottom at 0.3: 8 penetrate (z = 0.3, 0.8), 9 edges cross from z = 0.8; its 4
  // points are border points, the 4 below are propagated, at depth 0.7.
  // One cell wholly inside: 8 penetrate, no edge crosses, all 8 unreached, no depth.
  const Case cases[] = {{"pressed", 0.8, 1, 4, 9, 4, 0, 0, 0.2},
                        {"two layers", 0.3, 2, 8, 9, 4, 4, 0, 0.7},
                        {"inside", 0.1, 1, 8, 0, 0, 0, 8, 0.0}};
  for (const Case& k : cases) {
    std::vector<Body> bodies;
    bodies.push_back(box_body({3, 3, 1}, Vec3(-1, -1, 0), Vec3(2, 2, 1)));
    bodies.push_back(box_body({1, 1, k.layers}, Vec3(0.25, 0.25, k.bottom),
                              Vec3(0.75, 0.75, k.bottom + 0.5 * k.layers)));
    Contact c(bodies, ResponseMethod::consistent);
    c.run();
    const ResponseCounters& n = c.response.counters();
    EXPECT_EQ(n.penetrating_points, k.penetrating) << k.name;
    EXPECT_EQ(n.intersecting_edges, k.edges) << k.name;
    EXPECT_EQ(n.edges_without_crossing, 0u) << k.name;
    EXPECT_EQ(n.border_points, k.border) << k.name;
    EXPECT_EQ(n.propagated_points, k.propagated) << k.name;
    EXPECT_EQ(n.unreached_points, k.unreached) << k.name;
    EXPECT_NEAR(n.max_depth, k.max_depth, 16 * kEps) << k.name;
    EXPECT_GT(n.seconds, 0.0);
    for (const ContactForce& f : c.response.contacts()) {
      EXPECT_EQ(f.resolved, k.unreached == 0) << k.name;
      EXPECT_EQ(f.force.squaredNorm() > 0.0, k.unreached == 0) << k.name;
    }
    // The naive method answers every point from the nearest face: no border, no propagation.
    Contact naive(bodies, ResponseMethod::naive);
    naive.run();
    EXPECT_EQ(naive.response.counters().penetrating_points, k.penetrating);
    EXPECT_EQ(naive.response.counters().border_points +
                  naive.response.counters().propagated_points +
                  naive.response.counters().unreached_points +
                  naive.response.counters().intersecting_edges,
              0u);
  }
}

TEST(CollisionResponse, SelfContactOfTwoComponentsEqualsTwoBodies) {
  // One body made of two separate boxes that overlap in space, testing itself, answers the
  // same contacts as the two boxes given as two bodies.
  TetMeshData a = box_tet_mesh({3, 3, 2}, Vec3(0, 0, 0), Vec3(3, 3, 1));
  TetMeshData b = box_tet_mesh({2, 2, 2}, Vec3(0.6, 0.7, 0.75), Vec3(1.8, 1.9, 1.95));
  TetMeshData both = a;
  const auto offset = static_cast<std::uint32_t>(a.vertex_count());
  both.x.insert(both.x.end(), b.x.begin(), b.x.end());
  for (auto t : b.tets) {
    for (auto& v : t) v += offset;
    both.tets.push_back(t);
  }
  for (ResponseMethod method : {ResponseMethod::consistent, ResponseMethod::naive}) {
    std::vector<Body> two;
    two.emplace_back(a);
    two.emplace_back(b);
    Contact separate(std::move(two), method);
    separate.run();
    std::vector<Body> one;
    one.emplace_back(both);
    Contact joined(std::move(one), method);
    joined.self[0] = true;
    joined.run();
    ASSERT_GE(separate.response.contacts().size(), 10u);
    ASSERT_EQ(joined.response.contacts().size(), separate.response.contacts().size());
    for (const ContactForce& s : separate.response.contacts()) {
      const ContactForce* j = joined.find(0, s.vertex + (s.body_p == 1 ? offset : 0));
      ASSERT_NE(j, nullptr);
      EXPECT_EQ(j->resolved, s.resolved);
      EXPECT_NEAR(j->depth, s.depth, 1e-14);
      EXPECT_NEAR((j->force - s.force).norm(), 0.0, 1e-12);
    }
  }
}

// ---- linearization ---------------------------------------------------------------------------

// Central differences of a contact's force with respect to moving `which` vertices by h e_a.
template <class Move>
Mat3 central_difference(Contact& c, std::uint32_t body, std::uint32_t vertex, Move move,
                        bool reaction, int share) {
  constexpr double h = 1e-6;
  Mat3 d;
  for (int a = 0; a < 3; ++a) {
    Vec3 f[2];
    for (int s = 0; s < 2; ++s) {
      move(a, s == 0 ? h : -h);
      c.run();
      const ContactForce* k = c.find(body, vertex);
      EXPECT_NE(k, nullptr);
      f[s] = reaction ? Vec3(-k->weights[share] * k->force) : k->force;
      move(a, s == 0 ? -h : h);
    }
    d.col(a) = (f[0] - f[1]) / (2 * h);
  }
  c.run();
  return d;
}

TEST(CollisionLinearization, MatchesFiniteDifferencesWhereItClaimsTo) {
  // A planar contact (Q's top face flat) with P deformed and placed off Q's grid so that
  // every penetrating point lies strictly inside one tet of Q.
  std::mt19937 g(4);
  std::vector<Body> bodies;
  bodies.push_back(box_body({6, 6, 2}, Vec3(0, 0, 0), Vec3(6, 6, 2)));
  bodies.push_back(box_body({2, 2, 4}, Vec3(2.37, 2.21, 1.63), Vec3(4.37, 4.21, 2.63)));
  bodies[1].jitter(g, 0.02);
  constexpr double k = 100.0;
  // Each force is computed to a few dozen roundings of coordinates up to 6.5 (times k); the
  // difference quotient divides that by h = 1e-6, and the force is linear in the moved
  // coordinates, so nothing else enters.
  const double tolerance = 2 * 64 * kEps * 6.5 * k / 1e-6;
  for (ResponseMethod method : {ResponseMethod::consistent, ResponseMethod::naive}) {
    Contact c(bodies, method, k);
    c.run();
    ASSERT_EQ(c.response.counters().unreached_points, 0u);
    int checked = 0;
    const std::vector<ContactForce> contacts = c.response.contacts();
    for (const ContactForce& contact : contacts) {
      if (contact.body_p != 1) continue;
      const std::uint32_t v = contact.vertex;
      const ContactLinearization l = c.response.linearization(contact);
      // df_p/dp = -k A.
      const Mat3 dp = central_difference(
          c, 1, v, [&](int a, double h) { c.bodies[1].x[3 * v + a] += h; }, false, 0);
      EXPECT_LT((dp - l.block(0, 0)).norm(), tolerance) << "vertex " << v;
      // Translating Q: df_p/dq summed over the tet's vertices.
      const Mat3 dq = central_difference(
          c, 1, v,
          [&](int a, double h) {
            for (std::size_t i = a; i < c.bodies[0].x.size(); i += 3) c.bodies[0].x[i] += h;
          },
          false, 0);
      Mat3 blocks = Mat3::Zero();
      for (int j = 1; j < 5; ++j) blocks += l.block(0, j);
      EXPECT_LT((dq - blocks).norm(), tolerance) << "vertex " << v;
      // The reaction on q_j: the model freezes b_j; the change it drops is -F (grad b_j)^T.
      const Tet tet = tet_positions(c.bodies[0].state(), contact.tet);
      Eigen::Matrix4d m;
      for (int i = 0; i < 4; ++i) m.col(i) << tet[i], 1.0;
      const Eigen::Matrix4d inverse = m.inverse();
      for (int j = 0; j < 4; ++j) {
        const Mat3 dr = central_difference(
            c, 1, v, [&](int a, double h) { c.bodies[1].x[3 * v + a] += h; }, true, j);
        const Vec3 grad = inverse.row(j).head<3>().transpose();
        const Mat3 expected = l.block(j + 1, 0) - contact.force * grad.transpose();
        EXPECT_LT((dr - expected).norm(), tolerance) << "vertex " << v << " share " << j;
      }
      if (++checked == 6) break;
    }
  }
  // The naive method at a reentrant edge of an L-shaped Q: the nearest point is on the edge,
  // and df_p/dp = -k (I - t t^T) with t along it.
  std::vector<Body> ell;
  ell.push_back(box_body({2, 2, 1}, Vec3(0, 0, 0), Vec3(2, 2, 1),
                         [](int i, int j, int) { return !(i == 1 && j == 1); }));
  ell.push_back(box_body({1, 1, 1}, Vec3(0.83, 0.86, 0.41), Vec3(1.83, 1.86, 1.41)));
  Contact c(ell, ResponseMethod::naive, k);
  c.run();
  const ContactForce* corner = nullptr;
  for (const ContactForce& f : c.response.contacts()) {
    // The L's own vertices inside the small box are contacts too (body 0): their indices are
    // not the box's.
    if (f.body_p != 1) continue;
    if (vertex_position(c.bodies[1].x, f.vertex).isApprox(Vec3(0.83, 0.86, 0.41))) corner = &f;
  }
  ASSERT_NE(corner, nullptr);
  const Vec3 p(0.83, 0.86, 0.41);
  EXPECT_NEAR(corner->depth, (Vec3(1, 1, 0.41) - p).norm(), 1e-15);
  const ContactForce contact = *corner;
  const Mat3 expected = -k * (Mat3::Identity() - Vec3::UnitZ() * Vec3::UnitZ().transpose());
  EXPECT_LT((c.response.linearization(contact).block(0, 0) - expected).norm(), 1e-12);
  const Mat3 dp = central_difference(
      c, 1, contact.vertex, [&](int a, double h) { c.bodies[1].x[3 * contact.vertex + a] += h; },
      false, 0);
  EXPECT_LT((dp - expected).norm(), tolerance);
}

}  // namespace
}  // namespace odestudy
