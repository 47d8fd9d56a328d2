// The soft body: a volumetric mass-spring body on a tetrahedral mesh (lecture "Mesh-Erzeugung
// für Objekte mit Volumen": every tet vertex a mass, every tet edge a spring, each tet's mass
// density x volume spread evenly over its four vertices, the render surface anchored in the
// tets by barycentric coordinates), a builder of the spring network
// (problems/network/spring_network.hpp: the equation of motion, its invariants, K and D, the
// kernels) over the mesher's tet mesh (mesh/tet_mesh.hpp):
//
//   M x'' = f(x, v) = sum over tet edges of the notes' spring-damper force (problems/spring.hpp)
//                     + m_p g (0, 0, -1) per vertex                          gravity
//                     - anchor_ks (x_p - x_p^rest) per vertex                anchors
//                     + k_contact d n for vertices inside the obstacle        contact (f_coll)
//
//   m_p  = density sum over tets t at p of V_t / 4            (so sum m_p = density sum V_t)
//   l0_e = |x_j - x_i| at rest (the mesh is unstressed)
//   k_e  = E V_e / l0_e^2,   V_e = sum over tets t at edge e of V_t / 6      (stiffness=modulus)
//        = ks                                                                (stiffness=plain)
//
// Why E V_e / l0^2: a spring stretched by the strain eps = (L - l0)/l0 stores
// k_e l0^2 eps^2 / 2 = E V_e eps^2 / 2, and the V_e share the body's volume (sum V_e = sum V_t),
// so a uniform strain stores E eps^2 / 2 per unit volume, up to the lattice's geometric factor,
// whatever the spacing: refining the mesh keeps the body's stiffness and its mass (the
// ratio k_e / m_p ~ E / (density l0^2) grows as 1 / spacing^2, as the wave speed demands). A
// plain ks is offered as the notes' model: then the body stiffens as the mesh is refined (more
// springs in parallel per cross-section, each as stiff as before). k_e is the linear
// stiffness d|f|/dL; with law=strain the network's ks is k_e l0, so both laws give the same
// force for stiffness=modulus; for stiffness=plain the law reads ks as on the cloth.
//
// Initial state: the mesh at rest, moved as a rigid body with the velocity
//   v_p = (vx, vy, vz) + (wx, wy, wz) x (x_p - c),   c = the centre of mass,
// so that a body can be thrown (and spun) at the floor; pinned vertices start and stay at rest.
// pinned=lowest fixes the lowest layer of vertices: those with z <= z_min + spacing / 2 (in
// metres, spacing x scale), one layer of the Steiner grid when jitter <= 1/2.
//
// The surface: x_s = sum over k of w_k x_(tet_k) for each surface vertex (surface_positions),
// an affine function of the tet vertices, so an affine map of the body moves the surface by
// the same map. The projection's distance links are all the springs, its length scale the
// spacing; a plane's penetration limit is a tenth of the body's extent (its largest bounding-
// box edge).
//
// Defaults: the 2 x 1 x 1 box scaled to 20 x 10 x 10 cm (scale 0.1, spacing 0.35 of the mesh's
// units, one layer) with its lowest layer pinned, density 1000 kg/m^3, E = 1e5 Pa, kd = 0.01 N
// s/m, gravity, no obstacle, t_end = 1 s: a jelly block on a table, sagging and swinging.
// Numbers of the default body (vertices, the stiffest mode) are pinned by
// tests/test_softbody.cpp and given in the README.
#pragma once

#include <vector>

#include "odestudy/mesh/tet_mesh.hpp"
#include "odestudy/problems/network/spring_network.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {

class SoftBody final : public SpringNetwork {
 public:
  // Throws InvalidParameter (MeshInputError for the mesher's parameters) when the parameters
  // describe no body: an unreadable surface, an obstacle the body starts in or against.
  explicit SoftBody(const Parameters& p);

  const mesh::TetMesh& tet_mesh() const { return mesh_; }
  Eigen::Index surface_vertices() const {
    return static_cast<Eigen::Index>(mesh_.surface.vertices.size());
  }
  // x_s = sum w_k x_k of every surface vertex for the positions in y (the first dofs() entries
  // of a state, or the positions alone), particle-major, 3 per surface vertex.
  void surface_positions(CRef y, VRef out) const;
  Vec surface_positions(CRef y) const;

 private:
  SoftBody(const Parameters& p, mesh::TetMesh m);
  mesh::TetMesh mesh_;
};

// The network the parameters describe over the tet mesh m (built from the same parameters);
// the spring groups are "edges" alone. Throws InvalidParameter when the obstacle starts
// inside or against the body.
NetworkDescription softbody_description(const Parameters& p, const mesh::TetMesh& m);
// The same, meshing first (mesh::build_tet_mesh(mesh::mesh_options(p))).
NetworkDescription softbody_description(const Parameters& p);

// The per-edge volume shares V_e = sum over tets at edge e of V_t / 6, in the order of
// m.edges (they sum to the body's volume).
std::vector<double> edge_volumes(const mesh::TetMesh& m);

std::vector<ParameterSpec> softbody_parameters();
const ProblemEntry& softbody_entry();

}  // namespace odestudy
