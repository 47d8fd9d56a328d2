#include "odestudy/problems/cloth/cloth.hpp"

#include "odestudy/problems/network/parallel.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <stdexcept>

namespace odestudy {

namespace {

// Below this many springs a kernel runs on one thread: the fork and the barrier between
// colours (a few microseconds) would cost more than the second core gains.
constexpr std::size_t kParallelSprings = 16384;

// The record's spring with its law folded into k (k() of an absolute-law spring is ks).
Spring spring_of(double k, double kd, double l0) {
  return Spring{k, kd, l0, SpringLaw::absolute};
}

using Vec3Map = Eigen::Map<Vec3>;
using CVec3Map = Eigen::Map<const Vec3>;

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
      ParameterSpec::real("prestretch", 0.0, -0.9, 10.0, false,
                          "every spring starts stretched by this fraction: rest length = "
                          "initial length / (1 + prestretch); 0: unstressed, < 0: compressed"),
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
      size_(p.real("size")),
      rest_(grid_positions(n_, spacing_)),
      pinned_(pinned_particles(n_, pin_mode(p.choice("pinned")))),
      obstacle_(make_obstacle(p, p.real("size"))) {
  const SpringLaw law = p.choice("law") == "strain" ? SpringLaw::strain : SpringLaw::absolute;
  const double ks[] = {p.real("ks_structural"), p.real("ks_shear"), p.real("ks_bend")};
  const double stretch = 1.0 + p.real("prestretch");
  std::vector<DistanceLink> links;
  for (const GridLink& link : grid_links(n_)) {
    const double l0 =
        (rest_.segment<3>(3 * link.j) - rest_.segment<3>(3 * link.i)).norm() / stretch;
    const Spring spring{ks[static_cast<int>(link.type)], kd_, l0, law};
    springs_.push_back({link.i, link.j, spring, link.type});
    if (link.type == SpringType::structural) links.push_back({link.i, link.j, l0});
  }

  const Eigen::Index particles = n_ * n_;
  inverse_mass_ = Vec::Constant(3 * particles, 1.0 / particle_mass_);
  Vec particle_inverse_mass = Vec::Constant(particles, 1.0 / particle_mass_);
  for (Eigen::Index q : pinned_) {
    inverse_mass_.segment<3>(3 * q).setZero();
    particle_inverse_mass[q] = 0.0;
  }
  pack_springs();
  // The pattern's pairs in the kernels' order, so that packed spring s is pair s.
  std::vector<std::pair<Eigen::Index, Eigen::Index>> pairs;
  pairs.reserve(packed_.size());
  for (const PackedSpring& s : packed_) pairs.emplace_back(s.i, s.j);
  pattern_ = BlockPattern(particles, pairs);
  constraints_ = NetworkConstraints(std::move(links), std::move(particle_inverse_mass), pinned_,
                                    rest_, obstacle_, spacing_);
}

Vec Cloth::initial_state() const {
  Vec y = Vec::Zero(2 * dofs());
  y.head(dofs()) = rest_;
  return y;
}

void Cloth::pack_springs() {
  // Greedy colouring in grid order: each spring takes the lowest colour neither of its
  // particles has yet. A particle meets at most 12 springs, so at most 23 colours arise.
  using Mask = std::uint64_t;
  std::vector<Mask> used(static_cast<std::size_t>(n_ * n_), 0);
  std::vector<int> colour(springs_.size());
  int colours = 0;
  for (std::size_t s = 0; s < springs_.size(); ++s) {
    Mask& a = used[static_cast<std::size_t>(springs_[s].i)];
    Mask& b = used[static_cast<std::size_t>(springs_[s].j)];
    const Mask taken = a | b;
    if (~taken == 0) throw std::logic_error("cloth: more than 64 spring colours");
    const int c = std::countr_one(taken);
    a |= Mask{1} << c;
    b |= Mask{1} << c;
    colour[s] = c;
    colours = std::max(colours, c + 1);
  }
  // Counting sort by colour, stable: grid order within a colour.
  colour_begin_.assign(static_cast<std::size_t>(colours) + 1, 0);
  for (int c : colour) ++colour_begin_[static_cast<std::size_t>(c) + 1];
  for (std::size_t c = 0; c < static_cast<std::size_t>(colours); ++c)
    colour_begin_[c + 1] += colour_begin_[c];
  std::vector<std::size_t> next(colour_begin_.begin(), colour_begin_.end() - 1);
  packed_.resize(springs_.size());
  for (std::size_t s = 0; s < springs_.size(); ++s) {
    const ClothSpring& cs = springs_[s];
    packed_[next[static_cast<std::size_t>(colour[s])]++] = {
        static_cast<std::int32_t>(cs.i), static_cast<std::int32_t>(cs.j), cs.spring.k(),
        cs.spring.kd, cs.spring.l0};
  }
}

template <class Body>
void Cloth::for_each_spring(const Body& body) const {
  [[maybe_unused]] const int threads = kernel_threads();
#pragma omp parallel num_threads(threads) if (threads > 1 && packed_.size() >= kParallelSprings)
  for (std::size_t c = 0; c + 1 < colour_begin_.size(); ++c) {
    const auto begin = static_cast<std::ptrdiff_t>(colour_begin_[c]);
    const auto end = static_cast<std::ptrdiff_t>(colour_begin_[c + 1]);
    // The barrier at the end of the loop keeps colours apart.
#pragma omp for schedule(static)
    for (std::ptrdiff_t s = begin; s < end; ++s) body(static_cast<std::size_t>(s));
  }
}

template <class Body>
void Cloth::for_each_particle(const Body& body) const {
  [[maybe_unused]] const int threads = kernel_threads();
  const Eigen::Index particles = n_ * n_;
#pragma omp parallel for schedule(static) \
    num_threads(threads) if (threads > 1 && packed_.size() >= kParallelSprings)
  for (Eigen::Index p = 0; p < particles; ++p) body(p);
}

void Cloth::eval_force(double /*t*/, CRef x, CRef v, VRef f) const {
  const double* xs = x.data();
  const double* vs = v.data();
  double* fs = f.data();
  const double weight = -particle_mass_ * g_;
  for_each_particle([&](Eigen::Index p) { Vec3Map(fs + 3 * p) = Vec3(0.0, 0.0, weight); });
  for_each_spring([&](std::size_t k) {
    const PackedSpring& s = packed_[k];
    // The notes' spring-damper force on i; the force on j is its negative.
    const Vec3 fi =
        spring_force(spring_of(s.k, s.kd, s.l0), CVec3Map(xs + 3 * s.i), CVec3Map(xs + 3 * s.j),
                     CVec3Map(vs + 3 * s.i), CVec3Map(vs + 3 * s.j));
    Vec3Map(fs + 3 * s.i) += fi;
    Vec3Map(fs + 3 * s.j) -= fi;
  });
  if (anchor_ks_ == 0.0 && !obstacle_.active()) return;
  const double* rest = rest_.data();
  for_each_particle([&](Eigen::Index p) {
    // f -= anchor_ks (x - x_rest)
    Vec3Map fp(fs + 3 * p);
    const CVec3Map xp(xs + 3 * p);
    if (anchor_ks_ > 0.0) fp -= anchor_ks_ * (xp - CVec3Map(rest + 3 * p));
    Penetration pen;
    if (obstacle_.active() && obstacle_.penetrates(xp, pen)) fp += penalty_force(k_contact_, pen);
  });
}

Mat3 Cloth::pair_stiffness(const PackedSpring& s, CRef x, CRef v, Stiffness kind) const {
  const Spring spring = spring_of(s.k, s.kd, s.l0);
  const Vec3 xi = x.segment<3>(3 * s.i);
  const Vec3 xj = x.segment<3>(3 * s.j);
  Mat3 B = spring_stiffness_block(spring, xi, xj, kind == Stiffness::spring_definite);
  if (kind == Stiffness::exact && s.kd > 0.0)
    B += damper_position_block(spring, xi, xj, v.segment<3>(3 * s.i), v.segment<3>(3 * s.j));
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
  for_each_spring([&](std::size_t k) {
    const PackedSpring& s = packed_[k];
    if (K != nullptr) pattern_.add_pair(*K, k, pair_stiffness(s, x, v, kind));
    if (D != nullptr && s.kd > 0.0)
      pattern_.add_pair(*D, k,
                        damper_velocity_block(spring_of(s.k, s.kd, s.l0), x.segment<3>(3 * s.i),
                                              x.segment<3>(3 * s.j)));
  });
  if (K == nullptr || (anchor_ks_ == 0.0 && !obstacle_.active())) return;
  for_each_particle([&](Eigen::Index p) {
    Mat3 B;
    if (particle_stiffness(p, x, kind, B)) pattern_.add_diagonal(*K, p, B);
  });
}

void Cloth::apply_stiffness(double /*t*/, CRef x, CRef v, Stiffness kind, CRef p, VRef out) const {
  const double* ps = p.data();
  double* os = out.data();
  for_each_particle([&](Eigen::Index q) { Vec3Map(os + 3 * q).setZero(); });
  for_each_spring([&](std::size_t k) {
    const PackedSpring& s = packed_[k];
    // K_ii p_i + K_ij p_j = B (p_j - p_i) on i, and the negative on j.
    const Vec3 d =
        pair_stiffness(s, x, v, kind) * (CVec3Map(ps + 3 * s.j) - CVec3Map(ps + 3 * s.i));
    Vec3Map(os + 3 * s.i) += d;
    Vec3Map(os + 3 * s.j) -= d;
  });
  if (anchor_ks_ == 0.0 && !obstacle_.active()) return;
  for_each_particle([&](Eigen::Index q) {
    Mat3 B;
    if (particle_stiffness(q, x, kind, B)) Vec3Map(os + 3 * q) += B * CVec3Map(ps + 3 * q);
  });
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

std::optional<Problem::PenetrationLimit> Cloth::penetration_limit() const {
  constexpr double fraction = 0.1;
  if (obstacle_.shape() == Obstacle::Shape::sphere)
    return PenetrationLimit{fraction * obstacle_.radius(),
                            fmt::format("a tenth of the sphere radius {:g} m", obstacle_.radius())};
  if (obstacle_.shape() == Obstacle::Shape::plane)
    return PenetrationLimit{fraction * size_,
                            fmt::format("a tenth of the cloth size {:g} m", size_)};
  return std::nullopt;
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
