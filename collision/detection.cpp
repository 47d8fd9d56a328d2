#include "odestudy/collision/detection.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <tuple>

#include "odestudy/collision/predicates.hpp"

namespace odestudy {

bool excluded_vertex_tet(const TetBody& body, SelfSkip skip, std::uint32_t v, std::uint32_t t) {
  const auto& tet = body.tets()[t];
  for (std::uint32_t w : tet) {
    if (skip == SelfSkip::own_vertices ? v == w : body.adjacent_or_equal(v, w)) return true;
  }
  return false;
}

bool excluded_tet_pair(const TetBody& body, SelfSkip skip, std::uint32_t ta, std::uint32_t tb) {
  for (std::uint32_t v : body.tets()[ta]) {
    if (excluded_vertex_tet(body, skip, v, tb)) return true;
  }
  return false;
}

void CollisionDetector::mark_excluded(std::size_t b, const TetBody& body, std::uint32_t t) {
  if (++mark_stamp_ == 0) {
    std::fill(excluded_mark_.begin(), excluded_mark_.end(), 0u);
    mark_stamp_ = 1;
  }
  const std::uint32_t offset = vertex_offset_[b];
  for (std::uint32_t w : body.tets()[t]) {
    excluded_mark_[offset + w] = mark_stamp_;
    if (settings_.self_skip == SelfSkip::one_ring) {
      for (std::uint32_t n : body.neighbours(w)) excluded_mark_[offset + n] = mark_stamp_;
    }
  }
}

void CollisionDetector::prepare(std::span<const BodyState> bodies) {
  const std::size_t count = bodies.size();
  if (count >= std::size_t{1} << 16)
    throw std::invalid_argument("CollisionDetector: too many bodies");
  body_boxes_.resize(count);
  vertex_offset_.resize(count + 1);
  tet_offset_.resize(count + 1);
  std::size_t vertices = 0, tets = 0;
  double length_sum = 0.0, edges = 0.0;
  for (std::size_t b = 0; b < count; ++b) {
    const BodyState& body = bodies[b];
    if (body.body == nullptr || body.x.size() != 3 * body.body->vertex_count()) {
      throw std::invalid_argument("CollisionDetector: body " + std::to_string(b) +
                                  " has no mesh or not 3 positions per vertex");
    }
    vertex_offset_[b] = static_cast<std::uint32_t>(vertices);
    tet_offset_[b] = static_cast<std::uint32_t>(tets);
    vertices += body.body->vertex_count();
    tets += body.body->tets().size();
    if (vertices >= std::size_t{1} << 31 || tets >= std::size_t{1} << 31) {
      throw std::invalid_argument("CollisionDetector: more than 2^31 vertices or tets");
    }
    const auto n = static_cast<double>(body.body->edges().size());
    length_sum += n * body.body->mean_rest_edge_length();
    edges += n;
    Aabb box;
    for (std::uint32_t v = 0; v < body.body->vertex_count(); ++v) {
      box.extend(vertex_position(body.x, v));
    }
    body_boxes_[b] = box;
  }
  vertex_offset_[count] = static_cast<std::uint32_t>(vertices);
  tet_offset_[count] = static_cast<std::uint32_t>(tets);

  // The owner of every global index, when the bodies changed.
  if (vertex_offset_ != owner_vertex_offset_ || tet_offset_ != owner_tet_offset_) {
    tet_body_.resize(tets);
    for (std::size_t b = 0; b < count; ++b) {
      std::fill(tet_body_.begin() + tet_offset_[b], tet_body_.begin() + tet_offset_[b + 1],
                static_cast<std::uint32_t>(b));
    }
    excluded_mark_.assign(vertices, 0);
    mark_stamp_ = 0;
    owner_vertex_offset_ = vertex_offset_;
    owner_tet_offset_ = tet_offset_;
  }
  // The table: on the first call, and when the vertex count changes (its default size).
  if (points_.table_size() == 0 || vertices != configured_vertices_) {
    configured_vertices_ = vertices;
    const double l = settings_.cell_size > 0.0 ? settings_.cell_size
                     : edges > 0.0             ? length_sum / edges
                                               : 1.0;
    const std::size_t table = settings_.table_size > 0
                                  ? settings_.table_size
                                  : next_prime(2 * std::max<std::size_t>(vertices, 1));
    points_.configure(l, table, settings_.dense_cells);
    tet_boxes_.configure(table, settings_.dense_cells);
  }
}

void CollisionDetector::detect(std::span<const BodyState> bodies) {
  const auto start = std::chrono::steady_clock::now();
  counters_ = {};
  contacts_.clear();
  tet_pairs_.clear();
  counters_.vertex_candidates =
      for_each_vertex_tet_candidate(bodies, [&](std::uint32_t bt, std::uint32_t t, const Tet& tet,
                                                std::uint32_t bv, std::uint32_t v, const Vec3& p) {
        ++counters_.vertex_tests;
        PointContact c{bv, v, bt, t, {}};
        if (!point_in_tet(p, tet, &c.weights)) return;
        ++counters_.vertex_hits;
        // Here winding is the tet's own orientation sign; summed per vertex below.
        c.winding = orient3d(tet[0], tet[1], tet[2], tet[3]) > 0 ? 1 : -1;
        contacts_.push_back(c);
      });
  // One contact per (P, Q, vertex): the tet of smallest index, with the signed count of all.
  const auto same_point = [](const PointContact& a, const PointContact& b) {
    return a.body_p == b.body_p && a.body_q == b.body_q && a.vertex == b.vertex;
  };
  std::sort(contacts_.begin(), contacts_.end(), [](const PointContact& a, const PointContact& b) {
    return std::tie(a.body_p, a.body_q, a.vertex, a.tet) <
           std::tie(b.body_p, b.body_q, b.vertex, b.tet);
  });
  std::size_t kept = 0;
  for (std::size_t k = 0; k < contacts_.size(); ++kept) {
    std::int32_t winding = 0;
    std::size_t end = k;
    for (; end < contacts_.size() && same_point(contacts_[end], contacts_[k]); ++end) {
      winding += contacts_[end].winding;
    }
    contacts_[kept] = contacts_[k];
    contacts_[kept].winding = winding;
    k = end;
  }
  contacts_.resize(kept);
  counters_.penetrating_points = contacts_.size();

  if (settings_.tet_pairs) {
    for_each_tet_pair_slots(bodies, true, [&](std::uint32_t k, std::uint32_t m) {
      ++counters_.tet_candidates;
      if (tets_separated(tet_shapes_[k], tet_shapes_[m])) return;
      ++counters_.tet_exact_tests;
      if (!tets_intersect_exact(tet_shapes_[k], tet_shapes_[m])) return;
      const std::uint32_t a = std::min(tet_slot_id_[k], tet_slot_id_[m]);
      const std::uint32_t c = std::max(tet_slot_id_[k], tet_slot_id_[m]);
      const std::uint32_t ba = tet_body_[a], bc = tet_body_[c];
      tet_pairs_.push_back({ba, a - tet_offset_[ba], bc, c - tet_offset_[bc]});
    });
    std::sort(tet_pairs_.begin(), tet_pairs_.end());
    counters_.intersecting_tet_pairs = tet_pairs_.size();
  }
  counters_.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace odestudy
