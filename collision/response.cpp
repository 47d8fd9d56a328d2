#include "odestudy/collision/response.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <tuple>

#include "odestudy/collision/predicates.hpp"

namespace odestudy {

namespace {

// Whether surface triangle `tri` of a body is excluded for its own vertex v (self-contact).
bool excluded_triangle(const TetBody& body, SelfSkip skip, std::uint32_t v,
                       const std::array<std::uint32_t, 3>& tri) {
  for (std::uint32_t w : tri) {
    if (skip == SelfSkip::own_vertices ? v == w : body.adjacent_or_equal(v, w)) return true;
  }
  return false;
}

Aabb box_of_triangle(const BodyState& q, const std::array<std::uint32_t, 3>& tri) {
  Aabb box;
  for (std::uint32_t v : tri) box.extend(vertex_position(q.x, v));
  return box;
}

// Advances a stamp; at wrap-around the arrays it marks are reset so no old mark looks current.
template <class... Arrays>
std::uint32_t next_stamp(std::uint32_t& stamp, Arrays&... arrays) {
  if (++stamp == 0) {
    (std::fill(arrays.begin(), arrays.end(), 0u), ...);
    stamp = 1;
  }
  return stamp;
}

// The closest point of the triangle (a, b, c) to p and the feature it lies on (C. Ericson,
// "Real-Time Collision Detection", 2005, section 5.1.5, by Voronoi regions), with the
// derivative of the offset c - p with respect to p, -(I - dc/dp) = -A: A = n n^T on the face,
// I - t t^T on an edge of direction t, I at a vertex.
struct ClosestPoint {
  Vec3 point = Vec3::Zero();
  double distance2 = std::numeric_limits<double>::infinity();
  bool face = false;
  Mat3 projector = Mat3::Zero();
  Vec3 face_normal = Vec3::Zero();  // unit, (b - a) x (c - a) normalized
};

ClosestPoint closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  ClosestPoint r;
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const Vec3 n = ab.cross(ac);
  r.face_normal = n.norm() > 0.0 ? Vec3(n.normalized()) : Vec3::Zero();
  const auto vertex = [&](const Vec3& v) {
    r.point = v;
    r.projector = Mat3::Identity();
  };
  const auto edge = [&](const Vec3& from, const Vec3& to, double s) {
    const Vec3 d = to - from;
    r.point = from + s * d;
    const Vec3 t = d.normalized();
    r.projector = Mat3::Identity() - t * t.transpose();
  };
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  const double vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
  if (va >= 0.0 && vb >= 0.0 && vc >= 0.0 && va + vb + vc > 0.0) {
    // The projection on the plane lies in the closed triangle: the face (its edges included,
    // so that a projection onto an edge between two coplanar triangles is a face contact).
    const double denominator = 1.0 / (va + vb + vc);
    r.point = a + ab * (vb * denominator) + ac * (vc * denominator);
    r.face = true;
    r.projector = r.face_normal * r.face_normal.transpose();
  } else if (d1 <= 0.0 && d2 <= 0.0) {
    vertex(a);
  } else if (d3 >= 0.0 && d4 <= d3) {
    vertex(b);
  } else if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    edge(a, b, d1 / (d1 - d3));
  } else if (d6 >= 0.0 && d5 <= d6) {
    vertex(c);
  } else if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    edge(a, c, d2 / (d2 - d6));
  } else {
    // va <= 0: the edge bc (the only region left; also a degenerate triangle's fallback).
    const double s = (d4 - d3) + (d5 - d6);
    edge(b, c, s != 0.0 ? std::clamp((d4 - d3) / s, 0.0, 1.0) : 0.0);
  }
  r.distance2 = (r.point - p).squaredNorm();
  return r;
}

}  // namespace

PenaltyResponse::PenaltyResponse(ResponseSettings settings) : settings_(settings) {
  if (!(settings_.k_contact >= 0.0) || !std::isfinite(settings_.k_contact)) {
    throw std::invalid_argument("PenaltyResponse: k_contact must be finite and >= 0");
  }
}

void PenaltyResponse::compute(std::span<const BodyState> bodies,
                              const CollisionDetector& detector) {
  const auto start = std::chrono::steady_clock::now();
  counters_ = {};
  const auto& points = detector.point_contacts();
  contacts_.resize(points.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    const PointContact& p = points[k];
    if (p.body_p >= bodies.size() || p.body_q >= bodies.size()) {
      throw std::invalid_argument("PenaltyResponse: the contacts are not of these bodies");
    }
    const BodyState& q = bodies[p.body_q];
    ContactForce& c = contacts_[k];
    c = ContactForce{p.body_p, p.vertex, p.body_q, p.tet, q.body->tets()[p.tet], p.weights};
    // Not inside Q (response.hpp): consistent by the signed count, naive by the reported tet.
    if (settings_.method == ResponseMethod::consistent) {
      c.inverted = p.winding <= 0;
    } else {
      const auto& t = c.tet_vertices;
      c.inverted = orient3d(vertex_position(q.x, t[0]), vertex_position(q.x, t[1]),
                            vertex_position(q.x, t[2]), vertex_position(q.x, t[3])) <= 0;
    }
  }
  counters_.penetrating_points = contacts_.size();
  if (scratch_.size() < bodies.size()) scratch_.resize(bodies.size());
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    BodyScratch& s = scratch_[b];
    const std::size_t n = bodies[b].body->vertex_count();
    if (s.mark.size() != n) {
      s.mark.assign(n, 0);
      s.slot.assign(n, 0);
      s.normal_stamp.assign(n, 0);
      s.normal.assign(n, Vec3::Zero());
    }
  }
  if (next_stamp(call_stamp_) == 1) {
    for (BodyScratch& s : scratch_) std::fill(s.normal_stamp.begin(), s.normal_stamp.end(), 0u);
  }
  if (detector.table_size() > 0 && (triangles_.hash().cell_size() != detector.cell_size() ||
                                    triangles_.hash().table_size() != detector.table_size())) {
    triangles_.configure(detector.cell_size(), detector.table_size());
  }
  const SelfSkip skip = detector.settings().self_skip;
  for (std::size_t begin = 0; begin < contacts_.size();) {
    std::size_t end = begin + 1;
    while (end < contacts_.size() && contacts_[end].body_p == contacts_[begin].body_p &&
           contacts_[end].body_q == contacts_[begin].body_q) {
      ++end;
    }
    if (settings_.method == ResponseMethod::consistent) {
      consistent_pair(bodies, begin, end, skip);
    } else {
      naive_pair(bodies, begin, end, skip);
    }
    begin = end;
  }
  if (settings_.method == ResponseMethod::consistent) apply_lifetimes(bodies);
  for (ContactForce& c : contacts_) {
    if (c.inverted) {
      ++counters_.inverted_tet_points;
      continue;
    }
    if (!c.resolved) {
      ++counters_.unreached_points;
      continue;
    }
    c.force = settings_.k_contact * std::max(c.depth, 0.0) * c.direction;
    counters_.max_depth = std::max(counters_.max_depth, c.depth);
  }
  counters_.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

namespace {
template <class A, class B>
bool key_less(const A& a, const B& b) {
  return std::tie(a.body_p, a.body_q, a.vertex) < std::tie(b.body_p, b.body_q, b.vertex);
}
}  // namespace

void PenaltyResponse::apply_lifetimes(std::span<const BodyState> bodies) {
  // The depth of a live contact: along its direction, to the contact point moving with T.
  const auto live_depth = [&](const Live& l) {
    const BodyState& Q = bodies[l.body_q];
    Vec3 a = Vec3::Zero();
    for (int j = 0; j < 4; ++j) a += l.weights[j] * vertex_position(Q.x, l.tet_vertices[j]);
    return l.depth0 + l.direction.dot(a - vertex_position(bodies[l.body_p].x, l.vertex));
  };
  // c takes the live contact's reaction tet, weights, direction and depth d.
  const auto take_live = [](ContactForce& c, const Live& l, double d) {
    c.tet = l.tet;
    c.tet_vertices = l.tet_vertices;
    c.weights = l.weights;
    c.direction = l.direction;
    c.projector = c.direction * c.direction.transpose();
    c.depth = d;
    c.resolved = true;
  };
  std::size_t h = 0;
  const std::size_t detected = contacts_.size();
  depth0_.assign(detected, 0.0);
  live_seen_.assign(live_.size(), 0);
  for (std::size_t k = 0; k < detected; ++k) {
    ContactForce& c = contacts_[k];
    if (c.inverted) continue;  // not inside Q: a live contact goes on below, undetected
    while (h < live_.size() && key_less(live_[h], c)) ++h;
    if (h < live_.size() && !key_less(c, live_[h])) {
      const Live& l = live_[h];
      live_seen_[h] = 1;
      const double d = live_depth(l);
      if (d > 0.0) {
        take_live(c, l, d);
        depth0_[k] = l.depth0;
        continue;
      }
    }
    if (!c.resolved) continue;   // unreached and not live: no force
    if (!fresh_) c.depth = 0.0;  // it begins: its force starts at zero
    depth0_[k] = c.depth;        // p = sum b0_j q_j here: d = d0
  }
  // Live contacts whose point the detector no longer reports inside Q: on while d > 0, so that
  // the force ends at zero.
  for (std::size_t m = 0; m < live_.size(); ++m) {
    if (live_seen_[m]) continue;
    const Live& l = live_[m];
    const double d = live_depth(l);
    if (!(d > 0.0)) continue;
    ContactForce c{l.body_p, l.vertex, l.body_q};
    take_live(c, l, d);
    contacts_.push_back(c);
    depth0_.push_back(l.depth0);
  }
}

void PenaltyResponse::reset_history() {
  live_.clear();
  fresh_ = true;
}

void PenaltyResponse::commit() {
  live_.clear();
  fresh_ = false;
  if (settings_.method != ResponseMethod::consistent) return;
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    const ContactForce& c = contacts_[k];
    if (c.inverted || !c.resolved) continue;
    live_.push_back(
        {c.body_p, c.body_q, c.vertex, c.tet, c.tet_vertices, c.weights, c.direction, depth0_[k]});
  }
  std::sort(live_.begin(), live_.end(),
            [](const Live& a, const Live& b) { return key_less(a, b); });
}

const Vec3& PenaltyResponse::normal_of(const BodyState& q, std::uint32_t body, std::uint32_t v) {
  BodyScratch& s = scratch_[body];
  if (s.normal_stamp[v] != call_stamp_) {
    s.normal_stamp[v] = call_stamp_;
    s.normal[v] = q.body->vertex_normal(q.x, v);
  }
  return s.normal[v];
}

void PenaltyResponse::insert_surface(const BodyState& q, const Aabb* region) {
  triangles_.clear();
  const auto& surface = q.body->surface();
  for (std::size_t s = 0; s < surface.size(); ++s) {
    const Aabb box = box_of_triangle(q, surface[s]);
    if (region == nullptr || region->overlaps(box)) {
      triangles_.insert(static_cast<std::uint32_t>(s), box);
    }
  }
  triangles_.seal();
}

void PenaltyResponse::consistent_pair(std::span<const BodyState> bodies, std::size_t begin,
                                      std::size_t end, SelfSkip skip) {
  const std::uint32_t bp = contacts_[begin].body_p, bq = contacts_[begin].body_q;
  const BodyState& P = bodies[bp];
  const BodyState& Q = bodies[bq];
  const bool self = bp == bq;
  BodyScratch& S = scratch_[bp];
  const std::uint32_t stamp = next_stamp(pair_stamp_, S.mark);
  const std::size_t n = end - begin;
  for (std::size_t k = begin; k < end; ++k) {
    if (contacts_[k].inverted) continue;  // not inside Q: a free point
    S.mark[contacts_[k].vertex] = stamp;
    S.slot[contacts_[k].vertex] = static_cast<std::uint32_t>(k - begin);
  }
  const auto penetrating = [&](std::uint32_t v) { return S.mark[v] == stamp; };

  // Phase 2: the intersecting edges and the region they span.
  edges_.clear();
  Aabb region;
  for (std::size_t k = begin; k < end; ++k) {
    if (contacts_[k].inverted) continue;
    const std::uint32_t p = contacts_[k].vertex;
    for (std::uint32_t q : P.body->neighbours(p)) {
      if (penetrating(q)) continue;
      edges_.push_back({static_cast<std::uint32_t>(k - begin), q});
      region.extend(vertex_position(P.x, p));
      region.extend(vertex_position(P.x, q));
    }
  }
  counters_.intersecting_edges += edges_.size();
  sum_w_.assign(n, 0.0);
  sum_wd_.assign(n, 0.0);
  sum_wn_.assign(n, Vec3::Zero());
  on_surface_.assign(n, 0);
  if (!edges_.empty()) insert_surface(Q, &region);
  const auto& surface = Q.body->surface();
  for (const Edge& e : edges_) {
    const std::uint32_t pv = contacts_[begin + e.contact].vertex;
    const Vec3 p = vertex_position(P.x, pv), q = vertex_position(P.x, e.free);
    Aabb box;
    box.extend(p);
    box.extend(q);
    double best_t = std::numeric_limits<double>::infinity();
    std::uint32_t best_s = 0;
    SegmentCrossing best;
    triangles_.query(box, [&](std::uint32_t s) {
      const auto& tri = surface[s];
      if (self && (excluded_triangle(*P.body, skip, pv, tri) ||
                   excluded_triangle(*P.body, skip, e.free, tri))) {
        return;
      }
      SegmentCrossing c;
      if (!segment_crosses_triangle(p, q, vertex_position(Q.x, tri[0]),
                                    vertex_position(Q.x, tri[1]), vertex_position(Q.x, tri[2]),
                                    c)) {
        return;
      }
      if (c.t < best_t || (c.t == best_t && s < best_s)) {
        best_t = c.t;
        best_s = s;
        best = c;
      }
    });
    if (!(best_t <= 1.0)) {
      ++counters_.edges_without_crossing;
      continue;
    }
    // x_i and n_i = the interpolated vertex normals of the crossed triangle.
    const auto& tri = surface[best_s];
    const Vec3 x = p + best_t * (q - p);
    Vec3 normal = Vec3::Zero();
    for (int k = 0; k < 3; ++k) normal += best.lambda[k] * normal_of(Q, bq, tri[k]);
    const double norm = normal.norm();
    if (!(norm > 0.0)) continue;
    normal /= norm;
    const std::size_t k = e.contact;
    const Vec3 offset = x - p;
    const double distance2 = offset.squaredNorm();
    if (distance2 == 0.0) {
      // p on Q's surface: d = 0, r from the crossings at p alone (the limit w -> infinity).
      if (!on_surface_[k]) sum_wn_[k].setZero();
      on_surface_[k] = 1;
      sum_wn_[k] += normal;
    } else if (!on_surface_[k]) {
      const double w = 1.0 / distance2;  // w(x_i, p) = 1 / |x_i - p|^2
      sum_w_[k] += w;
      sum_wd_[k] += w * offset.dot(normal);
      sum_wn_[k] += w * normal;
    }
  }

  // Phase 3: the border points.
  assigned_.assign(n, 0);
  queued_.assign(n, 0);
  layer_.clear();
  for (std::size_t k = 0; k < n; ++k) {
    if (sum_w_[k] == 0.0 && !on_surface_[k]) continue;
    const double norm = sum_wn_[k].norm();
    if (!(norm > 0.0)) continue;  // the normals cancel: left to the propagation
    ContactForce& c = contacts_[begin + k];
    c.depth = on_surface_[k] ? 0.0 : sum_wd_[k] / sum_w_[k];
    c.direction = sum_wn_[k] / norm;
    c.resolved = c.border = true;
    assigned_[k] = queued_[k] = 1;
    layer_.push_back(static_cast<std::uint32_t>(k));
    ++counters_.border_points;
  }

  // Phase 4: breadth-first propagation, one layer at a time.
  while (!layer_.empty()) {
    next_layer_.clear();
    for (std::uint32_t k : layer_) {
      for (std::uint32_t q : P.body->neighbours(contacts_[begin + k].vertex)) {
        if (!penetrating(q)) continue;
        const std::uint32_t j = S.slot[q];
        if (queued_[j]) continue;
        queued_[j] = 1;
        next_layer_.push_back(j);
      }
    }
    // Each point of the new layer from its neighbours of earlier layers only.
    for (std::uint32_t j : next_layer_) {
      ContactForce& c = contacts_[begin + j];
      const Vec3 p = vertex_position(P.x, c.vertex);
      double sum_mu = 0.0, sum_value = 0.0;
      Vec3 sum_r = Vec3::Zero();
      for (std::uint32_t q : P.body->neighbours(c.vertex)) {
        if (!penetrating(q) || !assigned_[S.slot[q]]) continue;
        const ContactForce& ci = contacts_[begin + S.slot[q]];
        const Vec3 offset = vertex_position(P.x, q) - p;
        const double distance2 = offset.squaredNorm();
        if (!(distance2 > 0.0)) continue;   // coincident vertices carry no direction
        const double mu = 1.0 / distance2;  // mu(p_i, p) = 1 / |p_i - p|^2
        sum_mu += mu;
        sum_value += mu * (offset.dot(ci.direction) + ci.depth);
        sum_r += mu * ci.direction;
      }
      const double norm = sum_r.norm();
      if (sum_mu > 0.0 && norm > 0.0) {
        c.depth = sum_value / sum_mu;
        c.direction = sum_r / norm;
        c.resolved = true;
      }
    }
    layer_.clear();
    for (std::uint32_t j : next_layer_) {
      if (!contacts_[begin + j].resolved) continue;
      assigned_[j] = 1;
      layer_.push_back(j);
      ++counters_.propagated_points;
    }
  }
  for (std::size_t k = begin; k < end; ++k) {
    ContactForce& c = contacts_[k];
    if (c.resolved) c.projector = c.direction * c.direction.transpose();
  }
}

void PenaltyResponse::naive_pair(std::span<const BodyState> bodies, std::size_t begin,
                                 std::size_t end, SelfSkip skip) {
  const std::uint32_t bp = contacts_[begin].body_p, bq = contacts_[begin].body_q;
  const BodyState& P = bodies[bp];
  const BodyState& Q = bodies[bq];
  const bool self = bp == bq;
  const auto& surface = Q.body->surface();
  insert_surface(Q, nullptr);
  if (triangle_visit_.size() < surface.size()) triangle_visit_.resize(surface.size(), 0);
  const SpatialHash& hash = triangles_.hash();
  const double l = hash.cell_size();
  for (std::size_t k = begin; k < end; ++k) {
    ContactForce& c = contacts_[k];
    if (c.inverted) continue;
    const Vec3 p = vertex_position(P.x, c.vertex);
    const std::uint32_t stamp = next_stamp(search_stamp_, triangle_visit_);
    ClosestPoint best;
    const auto test = [&](const BoxHash::Item& item) {
      if (triangle_visit_[item.id] == stamp) return;
      triangle_visit_[item.id] = stamp;
      const auto& tri = surface[item.id];
      if (self && excluded_triangle(*P.body, skip, c.vertex, tri)) return;
      const ClosestPoint r =
          closest_point_on_triangle(p, vertex_position(Q.x, tri[0]), vertex_position(Q.x, tri[1]),
                                    vertex_position(Q.x, tri[2]));
      // Nearer, or as near within round-off (64 eps relative) and on a face where the best
      // so far is on an edge or vertex: the same point, classified as the face it lies in.
      const bool first = !std::isfinite(best.distance2);
      const double tie =
          first ? 0.0 : 64.0 * std::numeric_limits<double>::epsilon() * best.distance2;
      if (first || r.distance2 < best.distance2 - tie ||
          (r.distance2 <= best.distance2 + tie && r.face && !best.face)) {
        best = r;
      }
    };
    // Rings of cells around p's cell, nearest first: after ring R every box not yet seen is
    // in cells at least R + 1 away, hence at least R l from p; stop once the best is nearer.
    // Past as many cells as triangles, check the rest directly.
    triangles_.for_each_oversized(test);
    const Cell c0 = hash.cell_of(p);
    for (std::int32_t ring = 0;; ++ring) {
      const double side = 2.0 * ring + 1.0;
      if (side * side * side > static_cast<double>(triangles_.size())) {
        for (const BoxHash::Item& item : triangles_.items()) test(item);
        break;
      }
      for (std::int32_t dz = -ring; dz <= ring; ++dz) {
        for (std::int32_t dy = -ring; dy <= ring; ++dy) {
          const bool shell = std::abs(dz) == ring || std::abs(dy) == ring;
          for (std::int32_t dx = -ring; dx <= ring; dx += shell ? 1 : std::max(1, 2 * ring)) {
            triangles_.for_each_in_cell(Cell{c0.x + dx, c0.y + dy, c0.z + dz}, test);
          }
        }
      }
      if (best.distance2 <= (ring * l) * (ring * l)) break;
    }
    if (!std::isfinite(best.distance2)) continue;  // no surface to push toward
    const double d = std::sqrt(best.distance2);
    c.depth = d;
    c.direction = d > 0.0 ? Vec3((best.point - p) / d) : best.face_normal;
    c.projector = best.projector;
    c.resolved = c.direction.squaredNorm() > 0.0;
  }
}

void PenaltyResponse::add_forces(std::span<const std::span<double>> forces) const {
  for (const ContactForce& c : contacts_) {
    if (!c.resolved) continue;
    std::span<double> fp = forces[c.body_p], fq = forces[c.body_q];
    for (int a = 0; a < 3; ++a) fp[3 * std::size_t{c.vertex} + a] += c.force[a];
    for (int j = 0; j < 4; ++j) {
      for (int a = 0; a < 3; ++a)
        fq[3 * std::size_t{c.tet_vertices[j]} + a] -= c.weights[j] * c.force[a];
    }
  }
}

ContactLinearization PenaltyResponse::linearization(const ContactForce& c) const {
  ContactLinearization l;
  l.body = {c.body_p, c.body_q, c.body_q, c.body_q, c.body_q};
  l.vertex = {c.vertex, c.tet_vertices[0], c.tet_vertices[1], c.tet_vertices[2], c.tet_vertices[3]};
  l.g = {1.0, -c.weights[0], -c.weights[1], -c.weights[2], -c.weights[3]};
  // Zero where the force is: unresolved, or a depth <= 0 (the force's max(d, 0) is flat).
  if (c.resolved && c.depth > 0.0) l.k_projector = settings_.k_contact * c.projector;
  return l;
}

}  // namespace odestudy
