// The peers of bench_collision, each in a translation unit of its own so that their heavy
// headers are compiled once and only there: FCL's broad phases (libfcl-dev 0.7: dynamic AABB
// tree and spatial hashing) on the same boxes as our spatial hash, and CGAL's filtered
// predicates (Exact_predicates_inexact_constructions_kernel) for the tet-tet test and
// orient3d. Built when the package is found (ODESTUDY_HAVE_FCL, ODESTUDY_HAVE_CGAL).
#pragma once

#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "odestudy/collision/narrow_phase.hpp"
#include "odestudy/collision/tet_body.hpp"

namespace odestudy::bench {

// FCL: every tet of a body as an axis-aligned box object (its bounding box) in one manager,
// every vertex as a box of size zero at its position in another; candidates() moves every
// object to the body's current positions, updates both managers (refits the trees, or
// rehashes) and counts the (tet, vertex) pairs whose boxes overlap: our broad phase's
// candidates that pass its box test, before its exclusions.
class FclBroadPhase {
 public:
  enum class Kind { dynamic_aabb_tree, spatial_hashing };
  FclBroadPhase(Kind kind, const BodyState& body, double cell_size);
  ~FclBroadPhase();
  std::size_t candidates(const BodyState& body);

 private:
  void place_all(const BodyState& body);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// CGAL's do_intersect(Tetrahedron_3, Tetrahedron_3) with the filtered kernel over the pairs
// (converted once, at construction): how many intersect.
class CgalTetPairs {
 public:
  explicit CgalTetPairs(std::span<const std::pair<Tet, Tet>> pairs);
  ~CgalTetPairs();
  std::size_t count_intersecting() const;
  // CGAL::orientation over consecutive quadruples of points: sum of the signs.
  static long orientation_sum(std::span<const Vec3> points);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace odestudy::bench
