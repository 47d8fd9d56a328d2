#include "problems/cloth/cloth.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace odestudy {

namespace {

PinMode pin_mode(const std::string& name) {
  if (name == "corners") return PinMode::corners;
  if (name == "edge") return PinMode::edge;
  return PinMode::none;
}

// The obstacle the parameters describe; rejected as a whole when it starts inside or against
// the initial cloth, the square [0, size]^2 at z = 0.
Obstacle make_obstacle(const Parameters& p, double size) {
  const std::string& shape = p.choice("obstacle");
  if (shape == "sphere") {
    const Vec3 c(p.real("sphere_x"), p.real("sphere_y"), p.real("sphere_z"));
    const double r = p.real("sphere_radius");
    // The point of the square closest to the center.
    const Vec3 q(std::clamp(c.x(), 0.0, size), std::clamp(c.y(), 0.0, size), 0.0);
    if ((c - q).norm() <= r)
      throw InvalidParameter(fmt::format(
          "parameter obstacle: the sphere with center ({:g}, {:g}, {:g}) and radius {:g} "
          "intersects the initial cloth [0, {:g}]^2 x {{0}}; accepted: a sphere farther from "
          "the cloth than its radius",
          c.x(), c.y(), c.z(), r, size));
    return Obstacle::sphere(c, r);
  }
  if (shape == "plane") {
    const Vec3 normal(p.real("plane_nx"), p.real("plane_ny"), p.real("plane_nz"));
    if (normal.norm() == 0.0)
      throw InvalidParameter(
          "parameter plane_nx, plane_ny, plane_nz: the plane normal (0, 0, 0) is zero; "
          "accepted: a nonzero vector");
    const Obstacle plane = Obstacle::plane(normal, p.real("plane_offset"));
    // The square is convex: it is on the free side when its four corners are.
    for (const Vec3& corner :
         {Vec3(0, 0, 0), Vec3(size, 0, 0), Vec3(0, size, 0), Vec3(size, size, 0)}) {
      if (plane.normal().dot(corner) <= plane.offset())
        throw InvalidParameter(fmt::format(
            "parameter obstacle: the plane n . x = {:g} with n = ({:g}, {:g}, {:g}) cuts or "
            "touches the initial cloth [0, {:g}]^2 x {{0}}; accepted: a plane with the whole "
            "cloth on the side n . x > offset",
            plane.offset(), normal.x(), normal.y(), normal.z(), size));
    }
    return plane;
  }
  return Obstacle::none();
}

}  // namespace

std::vector<ParameterSpec> cloth_parameters() {
  return {
      ParameterSpec::integer("n", 10, 2, 1000, "particles per side of the square grid"),
      ParameterSpec::positive("size", 1.0, "edge length of the cloth [m]"),
      ParameterSpec::positive("mass", 1.0, "total mass, spread evenly over the particles [kg]"),
      ParameterSpec::non_negative("ks_structural", 1e4,
                                  "stiffness of the structural springs [N/m, N for strain]"),
      ParameterSpec::non_negative("ks_shear", 1e3, "stiffness of the shear springs"),
      ParameterSpec::non_negative("ks_bend", 1e2, "stiffness of the bend springs"),
      ParameterSpec::non_negative("kd", 1.0, "damper coefficient of every spring [N s/m]"),
      ParameterSpec::choice("law", {"absolute", "strain"}, 0,
                            "spring law: ks (L - l0), or ks (L - l0) / l0"),
      ParameterSpec::non_negative("g", 9.81, "gravity along -z [m/s^2]"),
      ParameterSpec::choice("pinned", {"none", "corners", "edge"}, 1,
                            "fixed particles: none, (0, n-1) and (n-1, n-1), or the row j = n-1"),
      ParameterSpec::non_negative("anchor_ks", 0.0,
                                  "stiffness of a spring from each particle to its rest position"),
      ParameterSpec::choice("obstacle", {"none", "sphere", "plane"}, 0,
                            "rigid obstacle with a penalty contact force"),
      ParameterSpec::real("sphere_x", 0.5, -1e300, 1e300, false, "sphere center x [m]"),
      ParameterSpec::real("sphere_y", 0.5, -1e300, 1e300, false, "sphere center y [m]"),
      ParameterSpec::real("sphere_z", -0.5, -1e300, 1e300, false, "sphere center z [m]"),
      ParameterSpec::positive("sphere_radius", 0.3, "sphere radius [m]"),
      ParameterSpec::real("plane_nx", 0.0, -1e300, 1e300, false, "plane normal x"),
      ParameterSpec::real("plane_ny", 0.0, -1e300, 1e300, false, "plane normal y"),
      ParameterSpec::real("plane_nz", 1.0, -1e300, 1e300, false, "plane normal z"),
      ParameterSpec::real("plane_offset", -0.5, -1e300, 1e300, false,
                          "plane n . x = offset (n normalized); n . x > offset is free [m]"),
      ParameterSpec::non_negative("k_contact", 1e4, "penalty stiffness of the obstacle [N/m]"),
  };
}

Cloth::Cloth(const Parameters& p)
    : MechanicalProblem(p),
      n_(p.integer("n")),
      spacing_(p.real("size") / static_cast<double>(n_ - 1)),
      particle_mass_(p.real("mass") / static_cast<double>(n_ * n_)),
      g_(p.real("g")),
      kd_(p.real("kd")),
      anchor_ks_(p.real("anchor_ks")),
      k_contact_(p.real("k_contact")),
      rest_(grid_positions(n_, spacing_)),
      pinned_(pinned_particles(n_, pin_mode(p.choice("pinned")))),
      obstacle_(make_obstacle(p, p.real("size"))) {
  const SpringLaw law = p.choice("law") == "strain" ? SpringLaw::strain : SpringLaw::absolute;
  const double ks[] = {p.real("ks_structural"), p.real("ks_shear"), p.real("ks_bend")};
  std::vector<std::pair<Eigen::Index, Eigen::Index>> pairs;
  std::vector<DistanceLink> links;
  for (const GridLink& link : grid_links(n_)) {
    const double l0 = (rest_.segment<3>(3 * link.j) - rest_.segment<3>(3 * link.i)).norm();
    const Spring spring{ks[static_cast<int>(link.type)], kd_, l0, law};
    springs_.push_back({link.i, link.j, spring, link.type});
    pairs.emplace_back(link.i, link.j);
    if (link.type == SpringType::structural) links.push_back({link.i, link.j, l0});
  }

  const Eigen::Index particles = n_ * n_;
  inverse_mass_ = Vec::Constant(3 * particles, 1.0 / particle_mass_);
  Vec particle_inverse_mass = Vec::Constant(particles, 1.0 / particle_mass_);
  for (Eigen::Index q : pinned_) {
    inverse_mass_.segment<3>(3 * q).setZero();
    particle_inverse_mass[q] = 0.0;
  }
  pattern_ = BlockPattern(particles, pairs);
  constraints_ = ClothConstraints(std::move(links), std::move(particle_inverse_mass), pinned_,
                                  rest_, obstacle_, spacing_);
}

Vec Cloth::initial_state() const {
  Vec y = Vec::Zero(2 * dofs());
  y.head(dofs()) = rest_;
  return y;
}

void Cloth::eval_force(double /*t*/, CRef x, CRef v, VRef f) const {
  f.setZero();
  const Eigen::Index particles = n_ * n_;
  for (Eigen::Index p = 0; p < particles; ++p) f[3 * p + 2] = -particle_mass_ * g_;
  for (const ClothSpring& s : springs_) {
    // The notes' spring-damper force on i; the force on j is its negative.
    const Vec3 fi = spring_force(s.spring, x.segment<3>(3 * s.i), x.segment<3>(3 * s.j),
                                 v.segment<3>(3 * s.i), v.segment<3>(3 * s.j));
    f.segment<3>(3 * s.i) += fi;
    f.segment<3>(3 * s.j) -= fi;
  }
  // f -= anchor_ks (x - x_rest)
  if (anchor_ks_ > 0.0) f -= anchor_ks_ * (x - rest_);
  if (obstacle_.active()) {
    Penetration pen;
    for (Eigen::Index p = 0; p < particles; ++p)
      if (obstacle_.penetrates(x.segment<3>(3 * p), pen))
        f.segment<3>(3 * p) += penalty_force(k_contact_, pen);
  }
}

Mat3 Cloth::pair_stiffness(const ClothSpring& s, CRef x, CRef v, Stiffness kind) const {
  const Vec3 xi = x.segment<3>(3 * s.i);
  const Vec3 xj = x.segment<3>(3 * s.j);
  Mat3 B = spring_stiffness_block(s.spring, xi, xj, kind == Stiffness::spring_definite);
  if (kind == Stiffness::exact && s.spring.kd > 0.0)
    B += damper_position_block(s.spring, xi, xj, v.segment<3>(3 * s.i), v.segment<3>(3 * s.j));
  return B;
}

bool Cloth::particle_stiffness(Eigen::Index p, CRef x, Stiffness kind, Mat3& B) const {
  // d/dx of -anchor_ks (x - x_rest) is -anchor_ks I.
  B = -anchor_ks_ * Mat3::Identity();
  bool nonzero = anchor_ks_ > 0.0;
  Penetration pen;
  if (obstacle_.active() && obstacle_.penetrates(x.segment<3>(3 * p), pen)) {
    B += penalty_stiffness(k_contact_, pen, kind == Stiffness::spring_definite);
    nonzero = true;
  }
  return nonzero;
}

void Cloth::eval_force_jacobians(double /*t*/, CRef x, CRef v, SpMat* K, SpMat* D,
                                 Stiffness kind) const {
  if (K != nullptr) pattern_.reset(*K);
  if (D != nullptr) pattern_.reset(*D);
  for (std::size_t k = 0; k < springs_.size(); ++k) {
    const ClothSpring& s = springs_[k];
    if (K != nullptr) pattern_.add_pair(*K, k, pair_stiffness(s, x, v, kind));
    if (D != nullptr && s.spring.kd > 0.0)
      pattern_.add_pair(
          *D, k, damper_velocity_block(s.spring, x.segment<3>(3 * s.i), x.segment<3>(3 * s.j)));
  }
  if (K == nullptr) return;
  Mat3 B;
  for (Eigen::Index p = 0; p < n_ * n_; ++p)
    if (particle_stiffness(p, x, kind, B)) pattern_.add_diagonal(*K, p, B);
}

void Cloth::apply_stiffness(double /*t*/, CRef x, CRef v, Stiffness kind, CRef p, VRef out) const {
  out.setZero();
  for (const ClothSpring& s : springs_) {
    // K_ii p_i + K_ij p_j = B (p_j - p_i) on i, and the negative on j.
    const Vec3 d = pair_stiffness(s, x, v, kind) * (p.segment<3>(3 * s.j) - p.segment<3>(3 * s.i));
    out.segment<3>(3 * s.i) += d;
    out.segment<3>(3 * s.j) -= d;
  }
  Mat3 B;
  for (Eigen::Index q = 0; q < n_ * n_; ++q)
    if (particle_stiffness(q, x, kind, B)) out.segment<3>(3 * q) += B * p.segment<3>(3 * q);
}

std::optional<double> Cloth::energy(CRef y) const {
  const Eigen::Index n = dofs();
  const auto x = y.head(n);
  const auto v = y.tail(n);
  double e = 0.5 * particle_mass_ * v.squaredNorm();
  for (const ClothSpring& s : springs_)
    e += spring_potential(s.spring, x.segment<3>(3 * s.i), x.segment<3>(3 * s.j));
  e += 0.5 * anchor_ks_ * (x - rest_).squaredNorm();
  Penetration pen;
  for (Eigen::Index p = 0; p < n_ * n_; ++p) {
    e += particle_mass_ * g_ * x[3 * p + 2];
    if (obstacle_.active() && obstacle_.penetrates(x.segment<3>(3 * p), pen))
      e += penalty_potential(k_contact_, pen);
  }
  return e;
}

std::optional<Vec> Cloth::momentum(CRef y) const {
  Vec p = Vec::Zero(3);
  const auto v = y.tail(dofs());
  for (Eigen::Index q = 0; q < n_ * n_; ++q) p += particle_mass_ * v.segment<3>(3 * q);
  return p;
}

std::optional<double> Cloth::penetration(CRef y) const {
  if (!obstacle_.active()) return std::nullopt;
  double deepest = 0.0;
  Penetration pen;
  for (Eigen::Index p = 0; p < n_ * n_; ++p)
    if (obstacle_.penetrates(y.segment<3>(3 * p), pen)) deepest = std::max(deepest, pen.depth);
  return deepest;
}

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
      /*audit_t_end=*/0.05};
  return entry;
}

}  // namespace odestudy
