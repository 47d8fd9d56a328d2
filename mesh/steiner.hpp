// Steiner points: the mass points of a volumetric body, spread evenly inside its surface and in
// a layer just outside it (the notes: "Steiner-Punkte gleichmäßig (evtl. zufällig) im Inneren
// verteilen; dito in einer Schicht über der Oberfläche"). The surface's own vertices are no
// mass points: the render geometry is anchored in the tets instead.
//
// Jittered grid: node (i, j, k) of the grid of spacing s sits at
//   x_ijk = o + s (i, j, k) + j_f s (u_0, u_1, u_2),  u_a uniform in [-1/2, 1/2),
// u_a drawn as SplitMix64::at(seed, 3 key + a), key = i + n_x (j + n_y k), so each node's
// offset is a function of (seed, node) alone. A node is kept when it is strictly inside the
// surface (Side_of_triangle_mesh), or when it is outside (or on the surface) within distance L
// of it: the layer. With jitter j_f < 1 two points of neighbouring nodes are never closer than
// (1 - j_f) s along the axis they differ in, and every point of the grid's interior is within
// rho = (sqrt 3 / 2)(1 + j_f) s of a node.
//
// Covering the surface: a surface vertex v lies in the convex hull of the points as soon as
// every grid node within R > 2 rho of v is a point. (Otherwise a plane through v has every
// point strictly on one side; the ball of radius R/2 on the other side, touching v, lies within
// R of v and holds a node, since R/2 > rho.) A layer of one spacing leaves some vertices at
// sharp convex corners outside the hull; cover_vertices adds, around those only, the nodes
// within R = 1.01 sqrt 3 (1 + j_f) s.
#pragma once

#include <cstdint>
#include <vector>

#include "odestudy/mesh/surface_io.hpp"

namespace odestudy::mesh {

// The grid over a box grown by `margin`.
struct SteinerGrid {
  Eigen::Vector3d origin;
  Eigen::Index n[3] = {0, 0, 0};
  double spacing = 0, jitter = 0;
  std::uint64_t seed = 0;

  Eigen::Vector3d node(Eigen::Index i, Eigen::Index j, Eigen::Index k) const;
  std::uint64_t key(Eigen::Index i, Eigen::Index j, Eigen::Index k) const {
    return static_cast<std::uint64_t>(i + n[0] * (j + n[1] * k));
  }
};

// The radius R around a vertex within which every node guarantees the vertex is covered.
double cover_radius(double spacing, double jitter);

// Throws MeshInputError (parameter "spacing") when the grid would have more than max_nodes
// nodes.
SteinerGrid steiner_grid(const Box3& box, double spacing, double margin, double jitter,
                         std::uint64_t seed, Eigen::Index max_nodes);

struct SteinerPoints {
  std::vector<Eigen::Vector3d> points;  // in grid order (k, then j, then i), then added ones
  std::vector<std::uint8_t> in_layer;   // 1: outside the surface, 0: strictly inside
  std::vector<std::uint64_t> keys;      // each point's grid node
  Eigen::Index inside = 0, layer = 0;
  Eigen::Index grid_nodes = 0;  // nodes of the grid
};

// The points of the grid inside the surface or within layer_thickness of it.
SteinerPoints steiner_points(const SteinerGrid& grid, const Box3& surface_box,
                             const SurfaceQuery& query, double layer_thickness);

// Adds every node within `radius` of one of `centres` that is not a point yet; returns how
// many it added.
Eigen::Index cover_vertices(const SteinerGrid& grid, const SurfaceQuery& query,
                            const std::vector<Eigen::Vector3d>& centres, double radius,
                            SteinerPoints& points);

}  // namespace odestudy::mesh
