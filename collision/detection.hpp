// Collision detection between any number of tet-mesh bodies, and of a body with itself
// (Teschner et al. 2003, "Optimized Spatial Hashing for Collision Detection of Deformable
// Objects"; the notes' "Kollisionserkennung": sort the tets into a hashed 3D grid, and on a
// collision in the table run the exact test between the two tets).
//
// Point contacts (the paper's pipeline, what the penalty response needs):
//   1. every vertex is hashed into its cell (spatial_hash.hpp);
//   2. every tet visits the cells of its bounding box; each vertex found there (of the true
//      cell) is a candidate pair (vertex, tet);
//   3. a candidate whose vertex lies in the tet's bounding box and that is not excluded
//      (below) gets the barycentric test (narrow_phase.hpp); a vertex inside a tet of
//      another body Q, or of its own body away from its neighbourhood, is a penetrating
//      point of its body in Q.
// A vertex is found in its one cell only, and a tet visits each cell once, so no candidate
// pair is produced twice, whatever the table size or hash collisions. A vertex inside
// several tets of Q (on a shared face, or where Q folds over itself) keeps the tet of smallest
// index, so the result does not depend on the table size, the cell size or the visiting order. Its
// `winding` is the signed number of the (closed, not excluded) tets of Q containing it: +1 for each
// positively oriented tet, -1 for each inverted one (orient3d <= 0, exact). Inside Q's volume it is
// >= 1 (2 on a face shared by two tets); where Q is folded, a point in one positive and one
// inverted tet, it is 0: the inverted tet covers its region with the negative orientation, and
// the point is outside Q's surface (its winding number about it is 0).
//
// Tet pairs (the notes' exact tet-tet test, optional): every tet's box is stored in the cell
// of its lower corner (BoxPairHash, a cell as wide as the widest box, so that each
// overlapping pair is found once, from one side), and each pair of tets whose boxes overlap
// is a candidate; candidates get the separating-plane filter (TetShape: the face normals and
// extents computed once a tet and call, not once a pair), and those it does not reject the
// exact test. The filter only rejects disjoint pairs, so the pairs found are the exact test's.
//
// Exclusions: vertices and tets of two different bodies are always tested. Within one body
// (only when its self_collision is set) a tet is not tested against its own vertices, which
// always touch it, nor, with SelfSkip::one_ring (the default), against the vertices sharing an
// edge with one of its vertices: in a valid mesh a vertex is never inside a tet of its
// one-ring unless that tet inverts, which is the elastic forces' business, not a contact. Tet
// pairs of one body are skipped when they share a vertex (they always touch) or, with
// one_ring, when a vertex of one shares an edge with a vertex of the other.
//
// Culling: a vertex is hashed only when its body tests itself or it lies in another body's
// bounding box, and a tet queries only when its body tests itself or its box overlaps another
// body's box. Both only drop pairs that cannot pass the narrow phase.
//
// Defaults: cell size l = the mean rest edge length of the bodies (the paper's optimum is
// about the mean edge length); table size T = the smallest prime >= 2 x the number of
// vertices. Memory is sized on the first call and when the bodies grow; later calls do not
// allocate.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <span>
#include <vector>

#include "odestudy/collision/narrow_phase.hpp"
#include "odestudy/collision/spatial_hash.hpp"
#include "odestudy/collision/tet_body.hpp"

namespace odestudy {

enum class SelfSkip { own_vertices, one_ring };

struct DetectionSettings {
  double cell_size = 0.0;      // l [m]; 0: the bodies' mean rest edge length
  std::size_t table_size = 0;  // T; 0: the smallest prime >= 2 x the vertex count
  SelfSkip self_skip = SelfSkip::one_ring;
  bool tet_pairs = false;  // also find the intersecting tet pairs (exact tet-tet test)
  // The tables' dense layout when the cells fit (spatial_hash.hpp); false: always the hash.
  // The same results either way.
  bool dense_cells = true;
};

// Vertex `vertex` of body P inside tet `tet` of body Q, with its barycentric coordinates.
struct PointContact {
  std::uint32_t body_p = 0, vertex = 0;
  std::uint32_t body_q = 0, tet = 0;
  std::array<double, 4> weights{};
  std::int32_t winding = 1;  // signed count of Q's tets containing the vertex (see above)
};

// Two intersecting tets, (body_a, tet_a) < (body_b, tet_b).
struct TetPair {
  std::uint32_t body_a = 0, tet_a = 0, body_b = 0, tet_b = 0;
  auto operator<=>(const TetPair&) const = default;
};

struct DetectionCounters {
  std::size_t vertex_candidates = 0;   // (vertex, tet) pairs sharing a cell (true cell)
  std::size_t vertex_tests = 0;        // barycentric tests: in the tet's box, not excluded
  std::size_t vertex_hits = 0;         // tests that found the vertex inside
  std::size_t penetrating_points = 0;  // distinct (vertex, other body) contacts
  std::size_t tet_candidates = 0;      // tet pairs with overlapping boxes, exclusions applied
  std::size_t tet_exact_tests = 0;     // candidates the separating-plane filter did not reject
  std::size_t intersecting_tet_pairs = 0;
  double seconds = 0.0;  // wall time of detect()
};

// Whether vertex v and tet t of one body are excluded from its self-collision tests.
bool excluded_vertex_tet(const TetBody& body, SelfSkip skip, std::uint32_t v, std::uint32_t t);
// Whether tets ta and tb of one body are excluded from its self-collision tests.
bool excluded_tet_pair(const TetBody& body, SelfSkip skip, std::uint32_t ta, std::uint32_t tb);

inline Tet tet_positions(const BodyState& b, std::uint32_t t) {
  const auto& tet = b.body->tets()[t];
  return {vertex_position(b.x, tet[0]), vertex_position(b.x, tet[1]), vertex_position(b.x, tet[2]),
          vertex_position(b.x, tet[3])};
}

inline Aabb box_of(const Tet& t) {
  Aabb box;
  for (const Vec3& v : t) box.extend(v);
  return box;
}

class CollisionDetector {
 public:
  explicit CollisionDetector(DetectionSettings settings = {}) : settings_(settings) {}

  const DetectionSettings& settings() const { return settings_; }
  // The cell size and table size in use (after the first call).
  double cell_size() const { return points_.cell_size(); }
  std::size_t table_size() const { return points_.table_size(); }
  // Whether the last vertex and tet-pair passes had their tables in the dense layout.
  bool dense() const { return points_.dense(); }
  bool tet_pairs_dense() const { return tet_boxes_.dense(); }

  // Finds the contacts at the bodies' current positions.
  void detect(std::span<const BodyState> bodies);

  // Sorted by (body_p, body_q, vertex).
  const std::vector<PointContact>& point_contacts() const { return contacts_; }
  // Sorted; empty unless settings().tet_pairs.
  const std::vector<TetPair>& tet_pairs() const { return tet_pairs_; }
  const DetectionCounters& counters() const { return counters_; }

  // The broad phases alone (detect() runs them with the narrow phase as visitor):
  // visit(body_t, t, tet, body_v, v, p) once for every pair (vertex v at p, tet t) to be
  // tested: found in the tet's cells, inside its box and not excluded. Returns the number of
  // (vertex, tet) pairs of bodies that may collide found in the tet's cells (true cell).
  template <class Visit>
  std::size_t for_each_vertex_tet_candidate(std::span<const BodyState> bodies, Visit&& visit);
  // visit(body_a, ta, body_b, tb) once for every candidate tet pair, (body_a, ta) < (body_b, tb).
  template <class Visit>
  void for_each_tet_pair_candidate(std::span<const BodyState> bodies, Visit&& visit);

 private:
  void prepare(std::span<const BodyState> bodies);
  // Marks (excluded_mark_ == mark_stamp_) the vertices that tet t of body b is not tested
  // against: its own, and with one_ring their neighbours. The same sets as
  // excluded_vertex_tet and excluded_tet_pair, found in O(1) per candidate.
  void mark_excluded(std::size_t b, const TetBody& body, std::uint32_t t);
  bool inside_other_body_box(std::size_t b, const Vec3& p) const {
    for (std::size_t c = 0; c < body_boxes_.size(); ++c) {
      if (c != b && body_boxes_[c].contains(p)) return true;
    }
    return false;
  }
  bool overlaps_other_body_box(std::size_t b, const Aabb& box) const {
    for (std::size_t c = 0; c < body_boxes_.size(); ++c) {
      if (c != b && body_boxes_[c].overlaps(box)) return true;
    }
    return false;
  }

  DetectionSettings settings_;
  PointHash points_;
  BoxPairHash tet_boxes_;
  std::vector<std::uint32_t> tet_slot_id_;                       // the global tet of each slot
  std::vector<std::array<std::uint32_t, 4>> tet_slot_vertices_;  // its global vertices
  std::vector<TetShape> tet_shapes_;                             // per slot, when detect() filters
  // visit(slot_a, slot_b) for every candidate tet pair, slot_a the tet whose pairs come one
  // after another; slots index tet_slot_id_ and tet_shapes_ (the inserted tets, in order).
  template <class Visit>
  void for_each_tet_pair_slots(std::span<const BodyState> bodies, bool shapes, Visit&& visit);

  std::vector<Aabb> body_boxes_;
  std::vector<std::uint32_t> vertex_offset_, tet_offset_;  // per body, and the totals last
  std::vector<std::uint32_t> tet_body_;                    // the body of each global tet
  std::vector<std::uint32_t> owner_vertex_offset_, owner_tet_offset_;  // what they were made for
  std::size_t configured_vertices_ = 0;
  std::vector<std::uint32_t> excluded_mark_;  // per global vertex
  std::uint32_t mark_stamp_ = 0;
  std::vector<PointContact> contacts_;
  std::vector<TetPair> tet_pairs_;
  DetectionCounters counters_;
};

template <class Visit>
std::size_t CollisionDetector::for_each_vertex_tet_candidate(std::span<const BodyState> bodies,
                                                             Visit&& visit) {
  prepare(bodies);
  points_.clear();
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const BodyState& body = bodies[b];
    const auto n = static_cast<std::uint32_t>(body.body->vertex_count());
    for (std::uint32_t v = 0; v < n; ++v) {
      const Vec3 p = vertex_position(body.x, v);
      if (body.self_collision || inside_other_body_box(b, p)) {
        points_.insert(points_.cell_of(p), vertex_offset_[b] + v,
                       {p.x(), p.y(), p.z(), static_cast<std::uint32_t>(b)});
      }
    }
  }
  points_.seal();
  std::size_t found = 0;
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const BodyState& body = bodies[b];
    const auto tets = static_cast<std::uint32_t>(body.body->tets().size());
    std::uint32_t marked_tet = ~std::uint32_t{0};
    for (std::uint32_t t = 0; t < tets; ++t) {
      const Tet tet = tet_positions(body, t);
      const Aabb box = box_of(tet);
      if (!body.self_collision && !overlaps_other_body_box(b, box)) continue;
      // The box test first: it is cheaper than the exclusion's adjacency lookups.
      const auto consider = [&](std::uint32_t id, const PointPayload& position) {
        const std::uint32_t bv = position.body;
        if (bv == b && !body.self_collision) return;
        ++found;
        const std::uint32_t v = id - vertex_offset_[bv];
        const Vec3 p(position.x, position.y, position.z);
        if (!box.contains(p)) return;
        if (bv == b) {
          // The tet's excluded vertices marked once, when its first own candidate appears.
          if (marked_tet != t) mark_excluded(b, *body.body, t);
          marked_tet = t;
          if (excluded_mark_[vertex_offset_[b] + v] == mark_stamp_) return;
        }
        visit(static_cast<std::uint32_t>(b), t, tet, bv, v, p);
      };
      const CellRange range = points_.cells_of(box);
      if (range.count() > static_cast<double>(points_.size())) {
        // More cells than hashed points (a huge or stretched tet): check the points directly.
        points_.for_each_entry([&](const Cell& c, std::uint32_t id, const PointPayload& position) {
          if (range.contains(c)) consider(id, position);
        });
      } else {
        range.for_each([&](const Cell& c) { points_.for_each_in_cell(c, consider); });
      }
    }
  }
  return found;
}

template <class Visit>
void CollisionDetector::for_each_tet_pair_slots(std::span<const BodyState> bodies, bool shapes,
                                                Visit&& visit) {
  prepare(bodies);
  tet_boxes_.clear();
  tet_slot_id_.clear();
  tet_slot_vertices_.clear();
  tet_shapes_.clear();
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const BodyState& body = bodies[b];
    const auto tets = static_cast<std::uint32_t>(body.body->tets().size());
    for (std::uint32_t t = 0; t < tets; ++t) {
      const Tet tet = tet_positions(body, t);
      const Aabb box = box_of(tet);
      if (body.self_collision || overlaps_other_body_box(b, box)) {
        tet_boxes_.insert(static_cast<std::uint32_t>(tet_slot_id_.size()), box);
        tet_slot_id_.push_back(tet_offset_[b] + t);
        const auto& vertices = body.body->tets()[t];
        tet_slot_vertices_.push_back(
            {vertex_offset_[b] + vertices[0], vertex_offset_[b] + vertices[1],
             vertex_offset_[b] + vertices[2], vertex_offset_[b] + vertices[3]});
        if (shapes) tet_shapes_.push_back(tet_shape(tet));
      }
    }
  }
  // Wider boxes than 4 cells (stretched tets) are checked against all: one such tet must not
  // set the cell size for all.
  tet_boxes_.seal(4.0 * points_.cell_size());
  // The pairs of one slot k come one after another: its body and marks are set up once.
  std::uint32_t current = ~std::uint32_t{0}, body_a = 0, first = 0, count = 0;
  bool self = false, marked = false;
  tet_boxes_.for_each_overlapping_pair([&](std::uint32_t k, std::uint32_t m) {
    if (k != current) {
      current = k;
      body_a = tet_body_[tet_slot_id_[k]];
      first = vertex_offset_[body_a];
      count = vertex_offset_[body_a + 1] - first;
      self = bodies[body_a].self_collision;
      marked = false;
    }
    // m's global vertices, read from one array: whether m is of k's body (its vertex ids in
    // the body's range) and, if so, whether one is among k's excluded vertices (the exclusion
    // is symmetric, so the side that finds the pair does not matter).
    const std::array<std::uint32_t, 4>& vm = tet_slot_vertices_[m];
    if (vm[0] - first < count) {
      if (!self) return;
      if (!marked)
        mark_excluded(body_a, *bodies[body_a].body, tet_slot_id_[k] - tet_offset_[body_a]);
      marked = true;
      const std::uint32_t* mark = excluded_mark_.data();
      if ((mark[vm[0]] == mark_stamp_) | (mark[vm[1]] == mark_stamp_) |
          (mark[vm[2]] == mark_stamp_) | (mark[vm[3]] == mark_stamp_))
        return;
    }
    visit(k, m);
  });
}

template <class Visit>
void CollisionDetector::for_each_tet_pair_candidate(std::span<const BodyState> bodies,
                                                    Visit&& visit) {
  for_each_tet_pair_slots(bodies, false, [&](std::uint32_t k, std::uint32_t m) {
    const std::uint32_t a = std::min(tet_slot_id_[k], tet_slot_id_[m]);
    const std::uint32_t c = std::max(tet_slot_id_[k], tet_slot_id_[m]);
    const std::uint32_t ba = tet_body_[a], bc = tet_body_[c];
    visit(ba, a - tet_offset_[ba], bc, c - tet_offset_[bc]);
  });
}

}  // namespace odestudy
