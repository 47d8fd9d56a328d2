#include "odestudy/problems/softbodies/softbodies.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "odestudy/collision/box_mesh.hpp"
#include "odestudy/mesh/tet_mesh.hpp"
#include "odestudy/problems/softbody/softbody.hpp"

namespace odestudy {

namespace {

using Eigen::Index;

// The parameters every body shares with the scene: the material and the mesher's randomness.
const std::vector<std::string>& shared_parameters() {
  static const std::vector<std::string> names = {"density", "stiffness", "E",      "ks",
                                                 "kd",      "law",       "jitter", "seed"};
  return names;
}

// A structured mesh (collision/box_mesh.hpp) as the mesher's TetMesh: the tets' volumes, the
// unique edges and the lumped volumes, what the soft-body builder reads (no render surface).
mesh::TetMesh structured_mesh(const TetMeshData& data) {
  mesh::TetMesh m;
  for (std::size_t v = 0; v < data.vertex_count(); ++v)
    m.vertices.push_back(vertex_position(data.x, static_cast<std::uint32_t>(v)));
  m.vertex_in_layer.assign(m.vertices.size(), 0);
  m.lumped_volume.assign(m.vertices.size(), 0.0);
  for (const auto& t : data.tets) {
    const std::array<Index, 4> tet = {t[0], t[1], t[2], t[3]};
    const Vec3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]],
               &d = m.vertices[t[3]];
    const double volume = (b - a).cross(c - a).dot(d - a) / 6.0;
    m.tets.push_back(tet);
    m.tet_volumes.push_back(volume);
    for (Index v : tet) m.lumped_volume[static_cast<std::size_t>(v)] += volume / 4.0;
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j)
        m.edges.push_back({std::min(tet[i], tet[j]), std::max(tet[i], tet[j])});
  }
  std::sort(m.edges.begin(), m.edges.end());
  m.edges.erase(std::unique(m.edges.begin(), m.edges.end()), m.edges.end());
  return m;
}

struct Box3 {
  Vec3 lo = Vec3::Constant(HUGE_VAL), hi = Vec3::Constant(-HUGE_VAL);
};

Box3 bounds(const mesh::TetMesh& m) {
  Box3 b;
  for (const Vec3& x : m.vertices) b.lo = b.lo.cwiseMin(x), b.hi = b.hi.cwiseMax(x);
  return b;
}

void translate(mesh::TetMesh& m, const Vec3& by) {
  for (Vec3& x : m.vertices) x += by;
  for (Vec3& x : m.surface.vertices) x += by;
}

// One body of a scene before it joins the network.
struct BodyPlan {
  std::string name;
  mesh::TetMesh mesh;  // in metres, where it starts
  Parameters params;   // the soft-body builder's: pins, rigid velocity, material
  std::vector<Index> extra_pins;
  Vec velocities;  // empty: the builder's rigid velocity
  bool self_collision = false;
};

Parameters body_parameters(const Parameters& p) {
  Parameters b(softbody_parameters());
  for (const std::string& name : shared_parameters()) b.set(name, p.text(name));
  b.set("pinned", "none");
  b.set_value("g", p.real("g"));
  return b;
}

// A body from the mesher: shape sphere or box at `scale` (the unit sphere; the box
// [-1, 1] x [-1/2, 1/2]^2), the Steiner spacing the scene's spacing in metres.
BodyPlan mesher_body(const Parameters& p, std::string name, const std::string& shape,
                     double scale) {
  BodyPlan b{std::move(name), {}, body_parameters(p), {}, {}, false};
  b.params.set("shape", shape);
  b.params.set_value("scale", scale);
  b.params.set_value("spacing", p.real("spacing") / scale);
  b.mesh = mesh::build_tet_mesh(mesh::mesh_options(b.params));
  return b;
}

// A structured body: cells of the scene's spacing filling [lo, hi] (rounded to whole cells).
BodyPlan structured_body(const Parameters& p, std::string name, const Vec3& lo, const Vec3& hi,
                         const CellMask& keep = {}) {
  const double h = p.real("spacing");
  std::array<int, 3> cells{};
  for (int a = 0; a < 3; ++a)
    cells[a] = std::max(1, static_cast<int>(std::lround((hi[a] - lo[a]) / h)));
  BodyPlan b{std::move(name),
             structured_mesh(box_tet_mesh(cells, lo, hi, keep)),
             body_parameters(p),
             {},
             {},
             false};
  b.params.set_value("scale", 1.0);
  b.params.set_value("spacing", h);
  return b;
}

void set_velocity(BodyPlan& b, const Vec3& v) {
  b.params.set_value("vx", v.x());
  b.params.set_value("vy", v.y());
  b.params.set_value("vz", v.z());
}

}  // namespace

struct SoftBodies::Scene {
  NetworkDescription description;
  std::vector<BodyContact::Body> bodies;
  SceneFacts facts;
  double limit = 0.0;
};

namespace {

std::vector<BodyPlan> pair_scene(const Parameters& p) {
  const double r = p.real("radius"), gap = p.real("gap"), speed = p.real("speed");
  std::vector<BodyPlan> plan;
  plan.push_back(mesher_body(p, "sphere", "sphere", r));
  plan.push_back(mesher_body(p, "box", "box", r));
  // The sphere left of x = -gap / 2, the box right of x = gap / 2, both centred on the axis.
  const Box3 a = bounds(plan[0].mesh), b = bounds(plan[1].mesh);
  translate(plan[0].mesh, Vec3(-0.5 * gap - a.hi.x(), -0.5 * (a.lo.y() + a.hi.y()),
                               -0.5 * (a.lo.z() + a.hi.z())));
  translate(plan[1].mesh,
            Vec3(0.5 * gap - b.lo.x(), -0.5 * (b.lo.y() + b.hi.y()), -0.5 * (b.lo.z() + b.hi.z())));
  set_velocity(plan[0], Vec3(0.5 * speed, 0.0, 0.0));
  set_velocity(plan[1], Vec3(-0.5 * speed, 0.0, 0.0));
  return plan;
}

std::vector<BodyPlan> slab_scene(const Parameters& p, SceneFacts& facts) {
  const double r = p.real("radius"), gap = p.real("gap"), t = p.real("thickness");
  std::vector<BodyPlan> plan;
  plan.push_back(mesher_body(p, "sphere", "sphere", r));
  const double half = 3.0 * r;
  plan.push_back(
      structured_body(p, "slab", Vec3(-half, -half, -0.5 * t), Vec3(half, half, 0.5 * t)));
  const Box3 a = bounds(plan[0].mesh);
  translate(plan[0].mesh, Vec3(-0.5 * (a.lo.x() + a.hi.x()), -0.5 * (a.lo.y() + a.hi.y()),
                               0.5 * t + gap - a.lo.z()));
  set_velocity(plan[0], Vec3(0.0, 0.0, -p.real("speed")));
  // The slab's rim: the vertices on its four side faces.
  BodyPlan& slab = plan[1];
  const double tol = 1e-9 * half;
  for (std::size_t v = 0; v < slab.mesh.vertices.size(); ++v) {
    const Vec3& x = slab.mesh.vertices[v];
    if (std::abs(std::abs(x.x()) - half) < tol || std::abs(std::abs(x.y()) - half) < tol)
      slab.extra_pins.push_back(static_cast<Index>(v));
  }
  facts.midplane_z = 0.0;
  facts.thickness = t;
  return plan;
}

std::vector<BodyPlan> press_scene(const Parameters& p, SceneFacts& facts) {
  const double depth = p.real("depth"), h = p.real("spacing");
  std::vector<BodyPlan> plan;
  plan.push_back(mesher_body(p, "block", "box", 0.06));
  const Box3 a = bounds(plan[0].mesh);
  const Vec3 size = a.hi - a.lo;
  if (depth >= size.z() || depth >= 0.1)
    throw InvalidParameter(fmt::format(
        "parameter depth: {:g} m is as deep as the block ({:.3g} m high) or the box (0.1 m); "
        "accepted: a depth below both",
        depth, size.z()));
  // The box's half width W: whole cells, at least one cell beyond the block on every side, so
  // that the block's edges cross the top face in triangles whose vertices are all inside that
  // face (their normals are its normal, and the consistent depth is exact).
  const double W = std::ceil(0.5 * std::max(size.x(), size.y()) / h + 1.0) * h;
  plan.push_back(structured_body(p, "box", Vec3(-W, -W, -0.1), Vec3(W, W, 0.0)));
  plan[1].params.set("pinned", "lowest");
  translate(plan[0].mesh,
            Vec3(-0.5 * (a.lo.x() + a.hi.x()), -0.5 * (a.lo.y() + a.hi.y()), -depth - a.lo.z()));
  facts.top_z = 0.0;
  facts.pressed_depth = depth;
  return plan;
}

std::vector<BodyPlan> self_scene(const Parameters& p) {
  const double h = p.real("spacing"), speed = p.real("speed");
  // Cells i in [0, 7), j in [0, 2), k in [0, 6): the base k < 2 and the arms i < 2, i >= 5.
  std::vector<BodyPlan> plan;
  plan.push_back(structured_body(p, "U", Vec3::Zero(), Vec3(7 * h, 2 * h, 6 * h),
                                 [](int i, int, int k) { return k < 2 || i < 2 || i >= 5; }));
  BodyPlan& u = plan[0];
  u.self_collision = true;
  // The arms close on each other, at speed / 2 at their tips, linearly in height above the base.
  u.velocities = Vec::Zero(3 * static_cast<Index>(u.mesh.vertices.size()));
  for (std::size_t v = 0; v < u.mesh.vertices.size(); ++v) {
    const Vec3& x = u.mesh.vertices[v];
    const double lift = std::max(0.0, (x.z() - 2 * h) / (4 * h));
    const double side = x.x() < 3.5 * h ? 1.0 : -1.0;
    u.velocities[3 * static_cast<Index>(v)] = side * 0.5 * speed * lift;
  }
  return plan;
}

// Joins the bodies' networks: particles, springs and links in body order.
void join_network(NetworkDescription& into, const NetworkDescription& d, Index first) {
  const auto append = [](Vec& a, const Vec& b) {
    Vec joined(a.size() + b.size());
    joined << a, b;
    a = std::move(joined);
  };
  append(into.rest_positions, d.rest_positions);
  append(into.masses, d.masses);
  append(into.initial_velocities, d.initial_velocities);
  for (NetworkSpring s : d.springs) {
    s.i += first, s.j += first;
    into.springs.push_back(s);
  }
  for (DistanceLink l : d.links) {
    l.i += first, l.j += first;
    into.links.push_back(l);
  }
  for (Index q : d.pinned) into.pinned.push_back(q + first);
}

}  // namespace

SoftBodies::Scene SoftBodies::build(const Parameters& p) {
  SoftBodies::Scene scene;
  SceneFacts& facts = scene.facts;
  facts.scene = p.choice("scene");
  std::vector<BodyPlan> plan = facts.scene == "pair"    ? pair_scene(p)
                               : facts.scene == "slab"  ? slab_scene(p, facts)
                               : facts.scene == "press" ? press_scene(p, facts)
                                                        : self_scene(p);
  NetworkDescription& d = scene.description;
  d.name = "softbodies";
  d.default_t_end = 0.2;
  d.groups = {"edges"};
  d.g = p.real("g");
  d.length_scale = p.real("spacing");
  double size = 0.0, thinnest = HUGE_VAL;
  Index first = 0;
  for (BodyPlan& b : plan) {
    NetworkDescription bd = softbody_description(b.params, b.mesh);
    for (Index q : b.extra_pins) bd.pinned.push_back(q);
    std::sort(bd.pinned.begin(), bd.pinned.end());
    bd.pinned.erase(std::unique(bd.pinned.begin(), bd.pinned.end()), bd.pinned.end());
    if (b.velocities.size() > 0) bd.initial_velocities = b.velocities;
    for (Index q : bd.pinned) bd.initial_velocities.segment<3>(3 * q).setZero();
    join_network(d, bd, first);
    const Box3 box = bounds(b.mesh);
    size = std::max(size, (box.hi - box.lo).maxCoeff());
    thinnest = std::min(thinnest, (box.hi - box.lo).minCoeff());
    std::vector<std::array<std::uint32_t, 4>> tets;
    for (const auto& t : b.mesh.tets)
      tets.push_back({static_cast<std::uint32_t>(t[0]), static_cast<std::uint32_t>(t[1]),
                      static_cast<std::uint32_t>(t[2]), static_cast<std::uint32_t>(t[3])});
    const Vec x = mesh::vertex_positions(b.mesh);
    scene.bodies.push_back(
        {std::make_unique<TetBody>(
             std::span<const double>(x.data(), static_cast<std::size_t>(x.size())),
             std::move(tets)),
         first, b.self_collision});
    facts.body_names.push_back(b.name);
    first += static_cast<Index>(b.mesh.vertices.size());
  }
  d.size = size;
  d.size_name = "the largest body's extent";
  scene.limit = 0.5 * thinnest;
  facts.k_contact =
      p.real("k_contact") > 0.0 ? p.real("k_contact") : p.real("E") * p.real("spacing");
  return scene;
}

SoftBodies::SoftBodies(const Parameters& p) : SoftBodies(p, build(p)) {}

SoftBodies::SoftBodies(const Parameters& p, Scene scene)
    : SpringNetwork(p, std::move(scene.description)),
      facts_(std::move(scene.facts)),
      limit_(scene.limit) {
  DetectionSettings detection;
  detection.cell_size = p.real("cell_size");
  ResponseSettings response;
  response.method =
      p.choice("response") == "naive" ? ResponseMethod::naive : ResponseMethod::consistent;
  response.k_contact = facts_.k_contact;
  auto contact = std::make_shared<BodyContact>(std::move(scene.bodies), detection, response);
  contact_ = contact;
  add_particle_force(contact);
}

Vec SoftBodies::initial_state() const {
  contact_->reset_history();
  return SpringNetwork::initial_state();
}

std::optional<double> SoftBodies::penetration(CRef y) const {
  return contact_->contacts_at(y.head(dofs())).counters().max_depth;
}

std::optional<Problem::PenetrationLimit> SoftBodies::penetration_limit() const {
  return PenetrationLimit{limit_,
                          fmt::format("half the thinnest body's extent {:.3g} m", 2.0 * limit_)};
}

std::vector<ParameterSpec> softbodies_parameters() {
  std::vector<ParameterSpec> specs = {
      ParameterSpec::choice("scene", {"pair", "slab", "press", "self"}, 0,
                            "pair: a sphere and a box colliding; slab: a sphere falling on a thin "
                            "slab pinned at its rim; press: a block pressed `depth` into a box; "
                            "self: a U closing its arms (self-contact)"),
      ParameterSpec::choice("response", {"naive", "consistent"}, 1,
                            "penalty depth and direction: the closest surface point (naive), or "
                            "Heidelberger et al. 2004's propagation from the intersecting edges"),
      ParameterSpec::non_negative("k_contact", 0.0,
                                  "penalty stiffness [N/m]; 0: E x spacing, the material's own "
                                  "stiffness per vertex"),
      ParameterSpec::non_negative("cell_size", 0.0,
                                  "spatial hash cell size [m]; 0: the mean rest edge length"),
      ParameterSpec::real("spacing", 0.02, 0.004, 0.05, false,
                          "edge length of the meshes (Steiner spacing, structured cells) [m]"),
      ParameterSpec::real("radius", 0.05, 0.01, 0.5, false, "sphere radius (pair, slab) [m]"),
      ParameterSpec::real("thickness", 0.02, 0.004, 0.2, false, "slab thickness [m]"),
      ParameterSpec::real("depth", 0.05, 0.0, 0.1, true,
                          "press: depth of the block's lowest vertex in the box [m]"),
      ParameterSpec::real("gap", 0.005, 0.0, 0.5, true,
                          "initial clearance between the bodies (pair, slab) [m]"),
      ParameterSpec::real("speed", 1.0, 0.0, 100.0, false,
                          "closing speed (pair: of the two bodies; slab: of the sphere; self: "
                          "of the arm tips) [m/s]"),
      ParameterSpec::non_negative("g", 0.0, "gravity along -z [m/s^2]"),
  };
  for (const ParameterSpec& s : softbody_parameters())
    if (std::find(shared_parameters().begin(), shared_parameters().end(), s.name) !=
        shared_parameters().end())
      specs.push_back(s);
  return specs;
}

const ProblemEntry& softbodies_entry() {
  static const ProblemEntry entry{
      "softbodies",
      "two or more tetrahedral soft bodies in one spring network with collision detection "
      "(spatial hash, exact tests) and naive or consistent penalty response between them: a "
      "pair colliding, a sphere on a thin slab, a block pressed into a box, a U in self-contact",
      softbodies_parameters(),
      /*mechanical=*/true,
      /*has_exact=*/false,
      /*has_energy=*/true,
      [](const Parameters& p) -> std::unique_ptr<Problem> {
        return std::make_unique<SoftBodies>(p);
      },
      /*audit_parameters=*/{"spacing=0.03"},
      /*audit_t_end=*/0.02};
  return entry;
}

}  // namespace odestudy
