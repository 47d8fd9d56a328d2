#include "odestudy/problems/cloth/cloth.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "odestudy/problems/network/obstacle_parameters.hpp"

namespace odestudy {

namespace {

double spacing_of(const Parameters& p) {
  return p.real("size") / static_cast<double>(p.integer("n") - 1);
}

double particle_mass_of(const Parameters& p) {
  const long n = p.integer("n");
  return p.real("mass") / static_cast<double>(n * n);
}

PinMode pin_mode(const std::string& name) {
  if (name == "corners") return PinMode::corners;
  if (name == "edge") return PinMode::edge;
  return PinMode::none;
}

// The obstacle the parameters describe; rejected as a whole when it starts inside or against
// the initial cloth, the square [0, size]^2 at z = 0.
Obstacle make_obstacle(const Parameters& p, double size) {
  const Obstacle o = obstacle_of(p);
  if (o.shape() == Obstacle::Shape::sphere) {
    const Vec3& c = o.center();
    const double r = o.radius();
    // The point of the square closest to the center.
    const Vec3 q(std::clamp(c.x(), 0.0, size), std::clamp(c.y(), 0.0, size), 0.0);
    if ((c - q).norm() <= r)
      throw InvalidParameter(fmt::format(
          "parameter obstacle: the sphere with center ({:g}, {:g}, {:g}) and radius {:g} "
          "intersects the initial cloth [0, {:g}]^2 x {{0}}; accepted: a sphere farther from "
          "the cloth than its radius",
          c.x(), c.y(), c.z(), r, size));
  }
  if (o.shape() == Obstacle::Shape::plane) {
    // The square is convex: it is on the free side when its four corners are.
    for (const Vec3& corner :
         {Vec3(0, 0, 0), Vec3(size, 0, 0), Vec3(0, size, 0), Vec3(size, size, 0)}) {
      if (o.normal().dot(corner) <= o.offset())
        throw InvalidParameter(fmt::format(
            "parameter obstacle: the plane n . x = {:g} with n = ({:g}, {:g}, {:g}) cuts or "
            "touches the initial cloth [0, {:g}]^2 x {{0}}; accepted: a plane with the whole "
            "cloth on the side n . x > offset",
            o.offset(), p.real("plane_nx"), p.real("plane_ny"), p.real("plane_nz"), size));
    }
  }
  return o;
}

}  // namespace

std::vector<ParameterSpec> cloth_parameters() {
  std::vector<ParameterSpec> specs = {
      ParameterSpec::integer(
          "n", 10, 2, 100000,
          "particles per side of the square grid (odestudy run refuses a size that would not "
          "fit in memory)"),
      ParameterSpec::positive("size", 1.0, "edge length of the cloth [m]"),
      ParameterSpec::positive("mass", 1.0, "total mass, spread evenly over the particles [kg]"),
      ParameterSpec::non_negative("ks_structural", 1e4,
                                  "stiffness of the structural springs [N/m, N for strain]"),
      ParameterSpec::non_negative("ks_shear", 1e3, "stiffness of the shear springs"),
      ParameterSpec::non_negative("ks_bend", 1e2, "stiffness of the bend springs"),
      ParameterSpec::non_negative("kd", 1.0, "damper coefficient of every spring [N s/m]"),
      ParameterSpec::choice("law", {"absolute", "strain"}, 0,
                            "spring law: ks (L - l0), or ks (L - l0) / l0"),
      ParameterSpec::real("prestretch", 0.0, -0.9, 10.0, false,
                          "every spring starts stretched by this fraction: rest length = "
                          "initial length / (1 + prestretch); 0: unstressed, < 0: compressed"),
      ParameterSpec::non_negative("g", 9.81, "gravity along -z [m/s^2]"),
      ParameterSpec::choice("pinned", {"none", "corners", "edge"}, 1,
                            "fixed particles: none, (0, n-1) and (n-1, n-1), or the row j = n-1"),
      ParameterSpec::non_negative("anchor_ks", 0.0,
                                  "stiffness of a spring from each particle to its rest position"),
  };
  for (ParameterSpec& s : obstacle_parameters({Vec3(0.5, 0.5, -0.5), 0.3, -0.5}))
    specs.push_back(s);
  return specs;
}

NetworkDescription cloth_description(const Parameters& p) {
  const Eigen::Index n = p.integer("n");
  NetworkDescription d;
  d.name = "cloth";
  d.default_t_end = 2.0;
  d.rest_positions = grid_positions(n, spacing_of(p));
  d.masses = Vec::Constant(n * n, particle_mass_of(p));
  const SpringLaw law = p.choice("law") == "strain" ? SpringLaw::strain : SpringLaw::absolute;
  const double ks[] = {p.real("ks_structural"), p.real("ks_shear"), p.real("ks_bend")};
  const double kd = p.real("kd");
  const double stretch = 1.0 + p.real("prestretch");
  d.groups = {"structural", "shear", "bend"};
  for (const GridLink& link : grid_links(n)) {
    const double l0 =
        (d.rest_positions.segment<3>(3 * link.j) - d.rest_positions.segment<3>(3 * link.i)).norm() /
        stretch;
    const int group = static_cast<int>(link.type);
    d.springs.push_back({link.i, link.j, Spring{ks[group], kd, l0, law}, group});
    // The projection's distance links are the structural springs.
    if (link.type == SpringType::structural) d.links.push_back({link.i, link.j, l0});
  }
  d.pinned = pinned_particles(n, pin_mode(p.choice("pinned")));
  d.g = p.real("g");
  d.anchor_ks = p.real("anchor_ks");
  d.obstacle = make_obstacle(p, p.real("size"));
  d.contact_stiffness = p.real("k_contact");
  d.length_scale = spacing_of(p);
  d.size = p.real("size");
  d.size_name = "the cloth size";
  return d;
}

Cloth::Cloth(const Parameters& p)
    : SpringNetwork(p, cloth_description(p)),
      n_(p.integer("n")),
      spacing_(spacing_of(p)),
      particle_mass_(particle_mass_of(p)) {}

const ProblemEntry& cloth_entry() {
  static const ProblemEntry entry{
      "cloth",
      "n x n cloth of structural, shear and bend springs under gravity, optionally pinned, "
      "anchored, and falling on a sphere or plane",
      cloth_parameters(),
      /*mechanical=*/true,
      /*has_exact=*/false,
      /*has_energy=*/true,
      [](const Parameters& p) -> std::unique_ptr<Problem> { return std::make_unique<Cloth>(p); },
      // The convergence audit runs a 4 x 4 cloth for 0.05 s: long enough for the springs to
      // respond to gravity (the stiffest period is 7.5 ms there), short enough for step counts
      // up to 2^18 and a CVODE reference.
      /*audit_parameters=*/{"n=4"},
      /*audit_t_end=*/0.05,
      // n^2 particles; structural 2 n (n - 1), shear 2 (n - 1)^2, bend 2 n (n - 2) springs.
      [](const Parameters& p) {
        const double n = static_cast<double>(p.integer("n"));
        return NetworkSize{
            n * n,
            2.0 * n * (n - 1.0) + 2.0 * (n - 1.0) * (n - 1.0) + 2.0 * n * std::max(0.0, n - 2.0),
            /*dimensions=*/2};
      }};
  return entry;
}

}  // namespace odestudy
