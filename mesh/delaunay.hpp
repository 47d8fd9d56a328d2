// The Delaunay tetrahedralization of the Steiner points and the location of the surface
// vertices in it. Implemented with CGAL's Delaunay_triangulation_3 over the
// Exact_predicates_inexact_constructions_kernel (mesh/cgal/delaunay_cgal.cpp): orientation and
// insphere tests are exact (filtered, with an exact fallback), so the triangulation is valid
// for any input and, through CGAL's symbolic perturbation of cospherical points, unique and
// independent of the insertion order. No CGAL header is needed to use it.
//
// Canonical form: each tet's corners are evenly permuted so that the smallest index comes
// first and the smaller of the other three second (the orientation is kept), and the tets are
// sorted lexicographically: the result depends only on the points, not on CGAL's memory order.
#pragma once

#include <Eigen/Core>

#include <array>
#include <vector>

namespace odestudy::mesh {

struct DelaunayTets {
  // Finite tets as point indices, positively oriented: det[b - a, c - a, d - a] > 0 by the
  // exact predicate.
  std::vector<std::array<Eigen::Index, 4>> tets;
  // neighbours[t][k]: the tet across the face opposite corner k, -1 on the convex hull.
  std::vector<std::array<Eigen::Index, 4>> neighbours;
  // For each query point: every finite tet that contains it in its closed interior (one
  // inside a tet, two on a face, more on an edge or at a vertex), ascending; empty outside the
  // convex hull of the points.
  std::vector<std::vector<Eigen::Index>> containing;
  // Points that coincided with an earlier one and so are no vertex of the triangulation.
  Eigen::Index duplicate_points = 0;
};

DelaunayTets delaunay_tetrahedralize(const std::vector<Eigen::Vector3d>& points,
                                     const std::vector<Eigen::Vector3d>& queries);

}  // namespace odestudy::mesh
