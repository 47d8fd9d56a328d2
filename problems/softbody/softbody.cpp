#include "odestudy/problems/softbody/softbody.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>

#include <algorithm>

#include "odestudy/problems/network/obstacle_parameters.hpp"

namespace odestudy {

namespace {

using Eigen::Index;

// The soft body's defaults for the mesher's parameters: a 20 x 10 x 10 cm block of a few
// hundred vertices (the mesher's own defaults mesh the unit sphere at 0.2, 1.2k vertices).
ParameterSpec with_default(ParameterSpec s) {
  if (s.name == "shape") s.default_value = 1;  // box
  if (s.name == "scale") s.default_value = 0.1;
  if (s.name == "spacing") s.default_value = 0.35;
  return s;
}

// The rigid velocity v + w x (x_p - c) of every unpinned vertex, c the centre of mass.
Vec initial_velocities(const Parameters& p, const Vec& x, const Vec& masses,
                       const std::vector<Index>& pinned) {
  const Vec3 v(p.real("vx"), p.real("vy"), p.real("vz"));
  const Vec3 w(p.real("wx"), p.real("wy"), p.real("wz"));
  Vec3 c = Vec3::Zero();
  for (Index k = 0; k < masses.size(); ++k) c += masses[k] * x.segment<3>(3 * k);
  c /= masses.sum();
  Vec u(x.size());
  for (Index k = 0; k < masses.size(); ++k)
    u.segment<3>(3 * k) = v + w.cross(Vec3(x.segment<3>(3 * k) - c));
  for (Index k : pinned) u.segment<3>(3 * k).setZero();
  return u;
}

// pinned=lowest: the vertices with z <= z_min + h / 2, h the spacing in metres.
std::vector<Index> pinned_vertices(const Parameters& p, const mesh::TetMesh& m) {
  std::vector<Index> pinned;
  if (p.choice("pinned") != "lowest") return pinned;
  double z_min = HUGE_VAL;
  for (const auto& x : m.vertices) z_min = std::min(z_min, x.z());
  const double cut = z_min + 0.5 * p.real("spacing") * p.real("scale");
  for (std::size_t k = 0; k < m.vertices.size(); ++k)
    if (m.vertices[k].z() <= cut) pinned.push_back(static_cast<Index>(k));
  return pinned;
}

// The obstacle, rejected when a vertex starts inside or on it.
Obstacle body_obstacle(const Parameters& p, const mesh::TetMesh& m) {
  const Obstacle o = obstacle_of(p);
  for (std::size_t k = 0; k < m.vertices.size(); ++k) {
    const Vec3& x = m.vertices[k];
    const double clearance = o.shape() == Obstacle::Shape::sphere
                                 ? (x - o.center()).norm() - o.radius()
                             : o.shape() == Obstacle::Shape::plane ? o.normal().dot(x) - o.offset()
                                                                   : 1.0;
    if (clearance <= 0.0)
      throw InvalidParameter(fmt::format(
          "parameter obstacle: the {} reaches vertex {} at ({:g}, {:g}, {:g}) of the initial "
          "body; accepted: an obstacle clear of every vertex (move it, or the body by scale)",
          p.choice("obstacle"), k, x.x(), x.y(), x.z()));
  }
  return o;
}

}  // namespace

std::vector<ParameterSpec> softbody_parameters() {
  std::vector<ParameterSpec> specs;
  for (ParameterSpec& s : mesh::mesh_parameter_specs()) specs.push_back(with_default(s));
  const std::vector<ParameterSpec> own = {
      ParameterSpec::choice("stiffness", {"modulus", "plain"}, 0,
                            "spring stiffness: k_e = E V_e / l0^2 (V_e the edge's share of "
                            "its tets' volume), or ks for every spring"),
      ParameterSpec::non_negative("E", 1e5,
                                  "Young's-modulus-like stiffness for stiffness=modulus [Pa]"),
      ParameterSpec::non_negative("ks", 100.0,
                                  "stiffness of every spring for stiffness=plain [N/m, N for "
                                  "strain]"),
      ParameterSpec::non_negative("kd", 0.01, "damper coefficient of every spring [N s/m]"),
      ParameterSpec::choice("law", {"absolute", "strain"}, 0,
                            "spring law: ks (L - l0), or ks (L - l0) / l0"),
      ParameterSpec::non_negative("g", 9.81, "gravity along -z [m/s^2]"),
      ParameterSpec::choice("pinned", {"none", "lowest"}, 1,
                            "fixed vertices: none, or the lowest layer (z <= z_min + spacing / "
                            "2, in metres)"),
      ParameterSpec::non_negative("anchor_ks", 0.0,
                                  "stiffness of a spring from each vertex to its rest position"),
      ParameterSpec::real("vx", 0.0, -1e300, 1e300, false, "initial velocity x [m/s]"),
      ParameterSpec::real("vy", 0.0, -1e300, 1e300, false, "initial velocity y [m/s]"),
      ParameterSpec::real("vz", 0.0, -1e300, 1e300, false, "initial velocity z [m/s]"),
      ParameterSpec::real("wx", 0.0, -1e300, 1e300, false,
                          "initial angular velocity about the centre of mass, x [rad/s]"),
      ParameterSpec::real("wy", 0.0, -1e300, 1e300, false, "initial angular velocity y [rad/s]"),
      ParameterSpec::real("wz", 0.0, -1e300, 1e300, false, "initial angular velocity z [rad/s]"),
  };
  specs.insert(specs.end(), own.begin(), own.end());
  // Clear of the default block (|z| <= 0.085 m): the floor 5 cm below it.
  for (ParameterSpec& s : obstacle_parameters({Vec3(0.0, 0.0, -0.4), 0.25, -0.15}))
    specs.push_back(s);
  return specs;
}

std::vector<double> edge_volumes(const mesh::TetMesh& m) {
  std::vector<double> share(m.edges.size(), 0.0);
  for (std::size_t t = 0; t < m.tets.size(); ++t) {
    const auto& tet = m.tets[t];
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) {
        const std::array<Index, 2> e = {std::min(tet[a], tet[b]), std::max(tet[a], tet[b])};
        // m.edges is sorted and holds every tet edge.
        const auto it = std::lower_bound(m.edges.begin(), m.edges.end(), e);
        share[static_cast<std::size_t>(it - m.edges.begin())] += m.tet_volumes[t] / 6.0;
      }
  }
  return share;
}

NetworkDescription softbody_description(const Parameters& p, const mesh::TetMesh& m) {
  const Index n = static_cast<Index>(m.vertices.size());
  NetworkDescription d;
  d.name = "softbody";
  d.default_t_end = 1.0;
  d.rest_positions = mesh::vertex_positions(m);
  const double density = p.real("density");
  d.masses.resize(n);
  for (Index k = 0; k < n; ++k) d.masses[k] = density * m.lumped_volume[k];
  const SpringLaw law = p.choice("law") == "strain" ? SpringLaw::strain : SpringLaw::absolute;
  const bool modulus = p.choice("stiffness") == "modulus";
  const std::vector<double> share = modulus ? edge_volumes(m) : std::vector<double>();
  const double E = p.real("E"), ks = p.real("ks"), kd = p.real("kd");
  d.groups = {"edges"};
  for (std::size_t e = 0; e < m.edges.size(); ++e) {
    const auto [i, j] = m.edges[e];
    const double l0 = (m.vertices[j] - m.vertices[i]).norm();
    // k_e = E V_e / l0^2 is the linear stiffness; the strain law divides its ks by l0.
    const double k =
        modulus ? E * share[e] / (l0 * l0) * (law == SpringLaw::strain ? l0 : 1.0) : ks;
    d.springs.push_back({i, j, Spring{k, kd, l0, law}, 0});
    d.links.push_back({i, j, l0});
  }
  d.pinned = pinned_vertices(p, m);
  d.initial_velocities = initial_velocities(p, d.rest_positions, d.masses, d.pinned);
  d.g = p.real("g");
  d.anchor_ks = p.real("anchor_ks");
  d.obstacle = body_obstacle(p, m);
  d.contact_stiffness = p.real("k_contact");
  d.length_scale = p.real("spacing") * p.real("scale");
  Vec3 lo = Vec3::Constant(HUGE_VAL), hi = Vec3::Constant(-HUGE_VAL);
  for (const auto& x : m.vertices) lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
  d.size = (hi - lo).maxCoeff();
  d.size_name = "the body's extent";
  return d;
}

NetworkDescription softbody_description(const Parameters& p) {
  return softbody_description(p, mesh::build_tet_mesh(mesh::mesh_options(p)));
}

SoftBody::SoftBody(const Parameters& p)
    : SoftBody(p, mesh::build_tet_mesh(mesh::mesh_options(p))) {}

SoftBody::SoftBody(const Parameters& p, mesh::TetMesh m)
    : SpringNetwork(p, softbody_description(p, m)), mesh_(std::move(m)) {}

void SoftBody::surface_positions(CRef y, VRef out) const {
  mesh::embed_surface(mesh_, y.head(dofs()), out);
}

Vec SoftBody::surface_positions(CRef y) const {
  Vec out(3 * surface_vertices());
  surface_positions(y, out);
  return out;
}

const ProblemEntry& softbody_entry() {
  static const ProblemEntry entry{
      "softbody",
      "tetrahedral soft body from a closed surface (built-in box, sphere, torus or a user's "
      "mesh): tet vertices as masses, tet edges as springs, optionally pinned, anchored, thrown "
      "and falling on a sphere or plane",
      softbody_parameters(),
      /*mechanical=*/true,
      /*has_exact=*/false,
      /*has_energy=*/true,
      [](const Parameters& p) -> std::unique_ptr<Problem> { return std::make_unique<SoftBody>(p); },
      /*audit_parameters=*/{"spacing=0.7"},
      /*audit_t_end=*/0.05};
  return entry;
}

}  // namespace odestudy
