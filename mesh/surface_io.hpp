// Reading and checking closed surfaces, and the geometric queries the mesher asks of them.
// Implemented with CGAL (mesh/cgal/surface_cgal.cpp); this header, like every installed
// header, needs none of CGAL's: users of the installed library compile without them.
//
//   read_surface     OFF, OBJ or STL (ASCII or binary) by the file's extension, through
//                    CGAL::IO::read_OFF / read_OBJ / read_STL (the polygon-soup readers; STL's
//                    duplicated corners merged into shared vertices); polygons with more than
//                    three corners split into a fan from their first corner
//   checked_surface  checked_topology (surface.hpp), then no self-intersections
//                    (CGAL::Polygon_mesh_processing::does_self_intersect), then the components
//                    oriented to bound a volume (orient_to_bound_a_volume: outer shells outward,
//                    cavities inward), so that enclosed_volume > 0
//   SurfaceQuery     inside / outside / on the surface (CGAL::Side_of_triangle_mesh: ray
//                    parity, exact predicates) and the squared distance to the surface (the
//                    same AABB tree), for points of the mesher
#pragma once

#include <memory>
#include <string>

#include "odestudy/mesh/surface.hpp"

namespace odestudy::mesh {

// Reads and checks the surface in `path`. Throws MeshInputError (parameter "file", value
// `path`) naming what is wrong: "no such file", "is a directory", "cannot open: <reason>",
// "unknown format '.ply'; accepted: .off, .obj, .stl", "empty: the file has no data",
// "unreadable as OFF: <the reader's complaint>", "empty: no triangles", the topology faults
// of checked_topology, "self-intersecting: ...".
TriangleMesh read_surface(const std::string& path);

// The geometric checks and the orientation, after checked_topology. `parameter` and `value`
// name the input in errors.
TriangleMesh checked_surface(TriangleMesh s, const std::string& parameter,
                             const std::string& value);

enum class Side { inside, on_surface, outside };

// Queries on a checked surface. Built once (an AABB tree over the triangles); each query
// is O(log n) on average. Not thread-safe.
class SurfaceQuery {
 public:
  explicit SurfaceQuery(const TriangleMesh& s);
  ~SurfaceQuery();
  SurfaceQuery(const SurfaceQuery&) = delete;
  SurfaceQuery& operator=(const SurfaceQuery&) = delete;

  Side side(const Eigen::Vector3d& p) const;
  double squared_distance(const Eigen::Vector3d& p) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace odestudy::mesh
