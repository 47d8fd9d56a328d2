// The mesher: a volumetric tet mesh of a closed surface, for a soft body made of masses and
// springs (lecture "Mesh-Erzeugung für Objekte mit Volumen": don't turn the render geometry
// into springs; spread Steiner points inside and in a layer above the surface,
// tetrahedralize, every vertex a mass, every tet edge a spring, each tet's mass density x
// volume spread evenly over its four vertices, the surface anchored by barycentric
// coordinates).
//
//   1. surface    a built-in shape (shapes.hpp) or a user's file (surface_io.hpp), checked:
//                 closed, 2-manifold, oriented, not self-intersecting; enclosed volume > 0
//   2. points     Steiner points on a jittered grid of spacing s (steiner.hpp): strictly
//                 inside, and outside within the layer's thickness L = layer s
//   3. Delaunay   their Delaunay tetrahedralization (delaunay.hpp, CGAL, exact predicates);
//                 when a surface vertex lies outside the points' convex hull (a sharp corner
//                 the layer does not wrap), the grid nodes within the covering radius of it
//                 are added (steiner.hpp: then it is inside the hull) and the points are
//                 triangulated again
//   4. select     keep the tets whose centroid lies in the surface grown by L: inside, or
//                 within distance L of the surface
//   5. anchor     locate each surface vertex; its tet is the one containing it with the largest
//                 smallest barycentric weight (a kept tet first; then the lowest index), kept
//                 even when step 4 dropped it; a vertex in no tet is an error (it cannot
//                 happen with cover_surface)
//   6. slivers    peel: repeatedly drop a tet on the boundary of the kept set (a face not
//                 shared with a kept tet) whose radius ratio 3 r / R is below min_radius_ratio,
//                 unless it anchors a surface vertex. Interior tets stay whatever their shape:
//                 all their edges are edges of kept neighbours, so dropping them would remove
//                 no spring, only leave a void (less mass, a hole) inside the body.
//   7. compact    only the vertices of kept tets, renumbered in point order; tets in canonical
//                 order; the unique edges; per-vertex lumped volume sum over incident tets of
//                 V_t / 4; positions (and the surface) multiplied by `scale`
//
// Deterministic: the same options give the same mesh bit for bit (the points come from
// SplitMix64 by grid node, the triangulation is unique for a point set and put in canonical
// order, every tie is broken by index).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "odestudy/mesh/surface.hpp"
#include "odestudy/mesh/tet_quality.hpp"
#include "odestudy/problems/parameters.hpp"

namespace odestudy::mesh {

struct MeshOptions {
  std::string shape = "sphere";  // sphere | box | torus | mesh
  std::string file;              // the surface for shape = mesh
  double scale = 1.0;            // metres per unit of the mesh
  double spacing = 0.2;          // of the Steiner grid, in the mesh's units
  double layer = 1.0;            // thickness of the outer layer, in spacings
  double jitter = 0.5;           // grid offsets, in spacings (uniform in +-jitter/2 per axis)
  std::uint64_t seed = 1;
  double min_radius_ratio = 0.1;  // boundary tets below it are peeled (step 6)
  bool cover_surface = true;      // add points around vertices outside the points' hull
  Eigen::Index max_grid_nodes = 2'000'000;
};

// The mesher's parameters, the same for `odestudy mesh` and for every problem built on a tet
// mesh: shape, file, scale, spacing, layer, jitter, seed, density, min_radius_ratio,
// cover_surface, max_grid_nodes.
std::vector<ParameterSpec> mesh_parameter_specs();

// The options from validated parameters; throws MeshInputError for a combination that is
// rejected as a whole (shape = mesh without a file, a file with a built-in shape).
MeshOptions mesh_options(const Parameters& p);

// x_s = sum over k of weights[k] x_(tets[tet][k]).
struct SurfaceEmbedding {
  Eigen::Index tet = -1;
  std::array<double, 4> weights{};
};

struct MeshStats {
  Eigen::Index grid_nodes = 0;         // Steiner grid nodes visited
  Eigen::Index steiner_inside = 0;     // points strictly inside
  Eigen::Index steiner_layer = 0;      // points in the outer layer
  Eigen::Index added_for_surface = 0;  // points added around uncovered surface vertices
  Eigen::Index delaunay_tets = 0;      // finite tets of the triangulation
  Eigen::Index dropped_outside = 0;    // step 4 (before step 5 restored the anchoring tets)
  Eigen::Index kept_for_surface = 0;   // tets step 4 dropped that step 5 keeps
  Eigen::Index dropped_slivers = 0;    // step 6
  Eigen::Index dropped_flat = 0;       // tets with a computed volume <= 0 (round-off), step 6
  Eigen::Index unused_points = 0;      // Steiner points in no kept tet
};

// Time of each step, in seconds: surface (reading, checking, the AABB tree), points,
// delaunay (with locating the surface vertices and, when needed, covering them), select,
// finish (anchoring, peeling, compaction, edges, volumes).
struct MeshTimings {
  double surface = 0, points = 0, delaunay = 0, select = 0, finish = 0;
  double total() const { return surface + points + delaunay + select + finish; }
};

struct TetMesh {
  std::vector<Eigen::Vector3d> vertices;           // the mass points, in metres
  std::vector<std::uint8_t> vertex_in_layer;       // 1: from the outer layer
  std::vector<std::array<Eigen::Index, 4>> tets;   // positively oriented
  std::vector<double> tet_volumes;                 // > 0
  std::vector<std::array<Eigen::Index, 2>> edges;  // unique, i < j, ascending: the springs
  std::vector<double> lumped_volume;               // per vertex: sum over incident tets of V_t / 4
  TriangleMesh surface;                            // the render surface, in metres
  std::vector<SurfaceEmbedding> embedding;         // per surface vertex
  MeshStats stats;
  MeshTimings seconds;      // wall time
  MeshTimings cpu_seconds;  // the meshing thread's CPU time (steadier on a loaded machine)
};

// Builds the mesh of the options' surface. Throws MeshInputError naming the parameter at
// fault (file, spacing, layer) for an input it cannot mesh.
TetMesh build_tet_mesh(const MeshOptions& o);

// The same for a surface already checked (checked_surface), in the mesh's units.
TetMesh build_tet_mesh(TriangleMesh surface, const MeshOptions& o);

// The deformed surface x_s = sum w_i x_i for tet-vertex positions x (particle-major, 3 n),
// written to out (3 m, particle-major).
void embed_surface(const TetMesh& m, const Eigen::Ref<const Eigen::VectorXd>& x,
                   Eigen::Ref<Eigen::VectorXd> out);

// Particle-major positions of the tet vertices (3 n).
Eigen::VectorXd vertex_positions(const TetMesh& m);

std::vector<TetQuality> tet_qualities(const TetMesh& m);

// What `odestudy mesh` prints.
struct MeshFacts {
  Eigen::Index vertices = 0, tets = 0, springs = 0, surface_vertices = 0, surface_triangles = 0;
  double volume = 0;           // sum of tet volumes, m^3
  double enclosed_volume = 0;  // of the input surface, m^3
  double density = 0, mass = 0;
  double min_tet_volume = 0;
  double min_dihedral_deg = 0;
  double max_aspect = 0;        // l_max / (2 sqrt 6 r_in), 1 for the regular tet
  double min_radius_ratio = 0;  // 3 r_in / R
  double barycentric_min = 0, barycentric_max = 0;  // over all anchoring weights
  // Surface vertices whose weights are all >= -1e-12 and sum to 1 within 1e-12.
  Eigen::Index embedded_surface_vertices = 0;
  double seconds = 0;
};

MeshFacts mesh_facts(const TetMesh& m, double density);

}  // namespace odestudy::mesh
