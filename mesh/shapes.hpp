// Built-in closed surfaces for tests and defaults, triangulated at a resolution tied to the
// mesher's spacing (edges of about `spacing`), outward oriented:
//   sphere  radius r: the icosahedron with each face cut into f^2 triangles (frequency
//           f = ceil(a / spacing), a = r / sin(2 pi / 5) its edge), vertices projected onto
//           the sphere; 10 f^2 + 2 vertices.           exact volume 4/3 pi r^3
//   box     half-extents (hx, hy, hz): each face a grid of squares split in two, n_a =
//           ceil(2 h_a / spacing) cells along axis a.   volume 8 hx hy hz, exact for the mesh
//   torus   around z, radii R > r: (R + r cos v) (cos u, sin u) and r sin v, on an n_u x n_v
//           grid, n_u = max(8, ceil(2 pi (R + r) / spacing)), n_v = max(6, ceil(2 pi r /
//           spacing)).                                   exact volume 2 pi^2 R r^2
// The sphere's and the torus' polyhedra are inscribed, so their enclosed volume approaches the
// exact one from below, as O(spacing^2).
#pragma once

#include "odestudy/mesh/surface.hpp"

namespace odestudy::mesh {

TriangleMesh sphere_surface(double radius, double spacing);
TriangleMesh box_surface(const Eigen::Vector3d& half_extents, double spacing);
TriangleMesh torus_surface(double major_radius, double minor_radius, double spacing);

// The built-in shapes of the mesher (shape = sphere | box | torus) in the mesh's own units,
// before `scale`: the unit sphere, the box [-1, 1] x [-0.5, 0.5] x [-0.5, 0.5], and the torus
// R = 1, r = 0.4.
struct BuiltinShape {
  TriangleMesh surface;
  double exact_volume = 0.0;  // of the smooth shape (the box's is the mesh's)
};
BuiltinShape builtin_shape(const std::string& name, double spacing);
// The smooth shape's bounding box (the mesh's lies inside it), known before the mesh is made.
Box3 builtin_bounds(const std::string& name);

}  // namespace odestudy::mesh
