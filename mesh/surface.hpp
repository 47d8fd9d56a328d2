// Closed triangle surfaces: the input of the mesher (a user's file or a built-in shape).
//
// A surface the mesher accepts is a closed, oriented 2-manifold without self-intersections:
//   closed          every edge lies in exactly two triangles (no boundary edge, none in three)
//   manifold        the triangles around every vertex form one fan (no two cones touching at a tip)
//   oriented        the two triangles of every edge traverse it in opposite directions
//   embedded        no two triangles intersect except in their shared edge or vertex
// and its orientation is normalized so that the enclosed volume is positive (outward normals,
// nested shells alternating).
//
// Enclosed volume by the divergence theorem (div x = 3):
//   V = (1/6) sum over triangles (a, b, c) of a . (b x c)
// exact for the polyhedron, whatever the origin.
#pragma once

#include <Eigen/Core>

#include <array>
#include <iosfwd>
#include <string>
#include <vector>

#include "odestudy/problems/parameters.hpp"

namespace odestudy::mesh {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<Eigen::Index, 3>> triangles;  // vertex indices, counter-clockwise seen
                                                       // from outside
};

// The volume enclosed by a closed, consistently oriented surface (negative when inside out).
double enclosed_volume(const TriangleMesh& s);

// Axis-aligned bounding box of the vertices.
struct Box3 {
  Eigen::Vector3d lo, hi;
};
Box3 bounding_box(const std::vector<Eigen::Vector3d>& points);

// A meshing input the mesher rejects: which parameter is at fault, its value, and what is
// wrong ("not closed: 3 boundary edges ..."). what() is one line for the user; the command
// line prints "--set <parameter>=<value>: <detail>".
class MeshInputError : public InvalidParameter {
 public:
  MeshInputError(std::string parameter, std::string value, std::string detail);
  const std::string& parameter() const { return parameter_; }
  const std::string& value() const { return value_; }
  const std::string& detail() const { return detail_; }

 private:
  std::string parameter_, value_, detail_;
};

// Checks the combinatorial conditions (closed, manifold, oriented) and drops vertices that no
// triangle uses. `parameter` and `value` name the input in the error (e.g. "file", the path).
// Throws MeshInputError: "empty: no triangles", "triangle 4 repeats vertex 7", "not closed:
// 3 boundary edges (the first between vertices 4 and 7)", "not a 2-manifold: ...", "not
// consistently oriented: ...". The geometric conditions (self-intersection) and the
// orientation's sign are checked by checked_surface (surface_io.hpp).
TriangleMesh checked_topology(TriangleMesh s, const std::string& parameter,
                              const std::string& value);

// Writers, each the plain form of its format, for tests and for users' round trips: OFF,
// Wavefront OBJ (v/f only), STL ASCII and binary (float coordinates, unit normals).
void write_off(const TriangleMesh& s, std::ostream& out);
void write_obj(const TriangleMesh& s, std::ostream& out);
void write_stl_ascii(const TriangleMesh& s, std::ostream& out);
void write_stl_binary(const TriangleMesh& s, std::ostream& out);

}  // namespace odestudy::mesh
