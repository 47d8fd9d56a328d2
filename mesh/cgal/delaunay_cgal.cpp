// The CGAL side of the tetrahedralization (delaunay.hpp): Delaunay_triangulation_3 over the
// Exact_predicates_inexact_constructions_kernel, its finite cells in canonical order, and the
// location of query points. The other translation unit with CGAL is surface_cgal.cpp.
#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Delaunay_triangulation_cell_base_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_cell_base_with_info_3.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>

#include <algorithm>
#include <numeric>

#include "odestudy/mesh/delaunay.hpp"

namespace odestudy::mesh {

namespace {

using Index = Eigen::Index;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_3<Index, K>;
using Cb = CGAL::Triangulation_cell_base_with_info_3<Index, K,
                                                     CGAL::Delaunay_triangulation_cell_base_3<K>>;
using Tds = CGAL::Triangulation_data_structure_3<Vb, Cb>;
using Delaunay = CGAL::Delaunay_triangulation_3<K, Tds>;
using Point = K::Point_3;

// The even permutation of (0, 1, 2, 3) that puts the smallest corner first and the smallest
// of the others second; the last two follow from the orientation.
std::array<int, 4> canonical_order(const std::array<Index, 4>& v) {
  // Each row is even; row k brings corner k to the front.
  static constexpr int front[4][4] = {{0, 1, 2, 3}, {1, 0, 3, 2}, {2, 3, 0, 1}, {3, 2, 1, 0}};
  const int k = static_cast<int>(std::min_element(v.begin(), v.end()) - v.begin());
  std::array<int, 4> p = {front[k][0], front[k][1], front[k][2], front[k][3]};
  // A cyclic shift of the last three is even too: rotate their smallest into second place.
  while (v[p[1]] > v[p[2]] || v[p[1]] > v[p[3]]) p = {p[0], p[2], p[3], p[1]};
  return p;
}

}  // namespace

DelaunayTets delaunay_tetrahedralize(const std::vector<Eigen::Vector3d>& points,
                                     const std::vector<Eigen::Vector3d>& queries) {
  std::vector<std::pair<Point, Index>> input;
  input.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i)
    input.emplace_back(Point(points[i].x(), points[i].y(), points[i].z()), static_cast<Index>(i));
  Delaunay dt(input.begin(), input.end());

  DelaunayTets out;
  out.duplicate_points = static_cast<Index>(points.size() - dt.number_of_vertices());
  // Finite cells with their corners in canonical order, then sorted.
  std::vector<Delaunay::Cell_handle> cells;
  std::vector<std::array<Index, 4>> corners;
  for (auto c : dt.finite_cell_handles()) {
    std::array<Index, 4> v;
    for (int k = 0; k < 4; ++k) v[k] = c->vertex(k)->info();
    const std::array<int, 4> p = canonical_order(v);
    cells.push_back(c);
    corners.push_back({v[p[0]], v[p[1]], v[p[2]], v[p[3]]});
    // Remember which CGAL corner each canonical corner is, for the neighbours below.
    c->info() = p[0] | p[1] << 2 | p[2] << 4 | p[3] << 6;
  }
  std::vector<std::size_t> order(cells.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return corners[a] < corners[b]; });
  std::vector<std::array<int, 4>> permutation(cells.size());
  for (std::size_t r = 0; r < order.size(); ++r) {
    const auto c = cells[order[r]];
    const Index code = c->info();
    for (int k = 0; k < 4; ++k) permutation[r][k] = static_cast<int>((code >> (2 * k)) & 3);
    c->info() = static_cast<Index>(r);
  }
  for (auto c = dt.all_cells_begin(); c != dt.all_cells_end(); ++c)
    if (dt.is_infinite(c)) c->info() = -1;
  out.tets.resize(cells.size());
  out.neighbours.resize(cells.size());
  for (std::size_t r = 0; r < order.size(); ++r) {
    const auto c = cells[order[r]];
    out.tets[r] = corners[order[r]];
    for (int k = 0; k < 4; ++k) out.neighbours[r][k] = c->neighbor(permutation[r][k])->info();
  }

  // Each query's containing cells: the located cell, and on a face, edge or vertex every
  // finite cell that shares it.
  out.containing.resize(queries.size());
  if (dt.dimension() < 3) return out;  // coplanar points: no tets, nothing contains a query
  Delaunay::Cell_handle hint;
  for (std::size_t q = 0; q < queries.size(); ++q) {
    Delaunay::Locate_type lt;
    int li = 0, lj = 0;
    const Point p(queries[q].x(), queries[q].y(), queries[q].z());
    const auto c = dt.locate(p, lt, li, lj, hint);
    hint = c;
    std::vector<Delaunay::Cell_handle> around;
    switch (lt) {
      case Delaunay::CELL:
        around.push_back(c);
        break;
      case Delaunay::FACET:
        around = {c, c->neighbor(li)};
        break;
      case Delaunay::EDGE: {
        auto circ = dt.incident_cells(c, li, lj), end = circ;
        do around.push_back(circ);
        while (++circ != end);
        break;
      }
      case Delaunay::VERTEX:
        dt.incident_cells(c->vertex(li), std::back_inserter(around));
        break;
      default:  // outside the convex hull (or a degenerate point set)
        break;
    }
    auto& list = out.containing[q];
    for (const auto& a : around)
      if (!dt.is_infinite(a)) list.push_back(a->info());
    std::sort(list.begin(), list.end());
  }
  return out;
}

}  // namespace odestudy::mesh
