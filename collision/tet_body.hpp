// A body for collision handling: the topology of a tet mesh, built once, and its current
// vertex positions, given per call. The library knows nothing else of a body (no masses, no
// springs, no integrator): positions in, contacts and forces out.
//
// Built from the rest positions and the tets (four vertex indices each, positively oriented:
// orient3d(v0, v1, v2, v3) > 0, see predicates.hpp): the unique edges, every vertex's
// neighbours along them (its one-ring), and the surface: the faces that belong to one tet
// only, oriented outward. The collision surface is this boundary of the tet mesh, not an
// embedded render surface: a point is inside a body exactly when it is inside one of its
// tets, and the consistent penalty depth is measured to the surface that bounds them.
// Vertex normals are the normalized sums of the incident surface triangles' area vectors
// (t1 - t0) x (t2 - t0) at the current positions: on a flat face they are its normal exactly.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace odestudy {

using Vec3 = Eigen::Vector3d;

// A tet mesh as plain data: positions x (3 per vertex, vertex-major) and tets.
struct TetMeshData {
  std::vector<double> x;
  std::vector<std::array<std::uint32_t, 4>> tets;
  std::size_t vertex_count() const { return x.size() / 3; }
};

inline Vec3 vertex_position(std::span<const double> x, std::uint32_t v) {
  return Vec3(x[3 * std::size_t{v}], x[3 * std::size_t{v} + 1], x[3 * std::size_t{v} + 2]);
}

class TetBody {
 public:
  // Throws std::invalid_argument for an index out of range, a repeated vertex in a tet or a
  // tet that is not positively oriented at the rest positions (misuse at setup).
  TetBody(std::span<const double> rest_positions, std::vector<std::array<std::uint32_t, 4>> tets);
  explicit TetBody(const TetMeshData& mesh) : TetBody(mesh.x, mesh.tets) {}

  std::size_t vertex_count() const { return vertex_count_; }
  const std::vector<std::array<std::uint32_t, 4>>& tets() const { return tets_; }
  // Unique edges (i < j), sorted.
  const std::vector<std::array<std::uint32_t, 2>>& edges() const { return edges_; }
  // The surface triangles, outward: (t1 - t0) x (t2 - t0) points out of the body.
  const std::vector<std::array<std::uint32_t, 3>>& surface() const { return surface_; }

  // The neighbours of v along edges, sorted.
  std::span<const std::uint32_t> neighbours(std::uint32_t v) const {
    return {neighbours_.data() + neighbour_start_[v], neighbours_.data() + neighbour_start_[v + 1]};
  }
  // True when v == w or v and w share an edge.
  bool adjacent_or_equal(std::uint32_t v, std::uint32_t w) const;
  // The surface triangles incident to v (indices into surface()).
  std::span<const std::uint32_t> surface_triangles_of(std::uint32_t v) const {
    return {vertex_triangles_.data() + vertex_triangle_start_[v],
            vertex_triangles_.data() + vertex_triangle_start_[v + 1]};
  }
  bool on_surface(std::uint32_t v) const {
    return vertex_triangle_start_[v + 1] > vertex_triangle_start_[v];
  }

  double mean_rest_edge_length() const { return mean_rest_edge_length_; }

  // The unit vertex normal of surface vertex v at positions x (zero for an interior vertex or
  // when the incident area vectors cancel).
  Vec3 vertex_normal(std::span<const double> x, std::uint32_t v) const;

 private:
  std::size_t vertex_count_ = 0;
  std::vector<std::array<std::uint32_t, 4>> tets_;
  std::vector<std::array<std::uint32_t, 2>> edges_;
  std::vector<std::array<std::uint32_t, 3>> surface_;
  std::vector<std::uint32_t> neighbour_start_, neighbours_;
  std::vector<std::uint32_t> vertex_triangle_start_, vertex_triangles_;
  double mean_rest_edge_length_ = 0.0;
};

// A body at its current positions, as the detection and the response take it.
struct BodyState {
  const TetBody* body = nullptr;
  std::span<const double> x;    // 3 per vertex, vertex-major (a slice of a state vector)
  bool self_collision = false;  // also detect and answer contacts of the body with itself
};

}  // namespace odestudy
