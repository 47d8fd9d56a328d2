#include "odestudy/problems/network/spring_network.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "odestudy/problems/network/parallel.hpp"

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

// Rejects a description the network cannot represent; fills in the optional initial state.
void check_and_complete(NetworkDescription& d) {
  const auto fail = [&](const std::string& what) {
    throw std::invalid_argument(fmt::format("spring network '{}': {}", d.name, what));
  };
  const Eigen::Index n = d.masses.size();
  if (n == 0) fail("no particles");
  if (n > std::numeric_limits<std::int32_t>::max()) fail("more particles than 32-bit indices hold");
  if (d.rest_positions.size() != 3 * n) fail("rest_positions must have 3 entries per particle");
  if (d.initial_positions.size() == 0) d.initial_positions = d.rest_positions;
  if (d.initial_velocities.size() == 0) d.initial_velocities = Vec::Zero(3 * n);
  if (d.initial_positions.size() != 3 * n || d.initial_velocities.size() != 3 * n)
    fail("initial_positions and initial_velocities must have 3 entries per particle");
  if (!(d.masses.array() > 0.0).all() || !d.masses.allFinite()) fail("every mass must be > 0");
  const auto particle = [&](Eigen::Index p) { return p >= 0 && p < n; };
  for (const NetworkSpring& s : d.springs) {
    if (!particle(s.i) || !particle(s.j) || s.i == s.j)
      fail(fmt::format("spring ({}, {}) does not join two particles of {}", s.i, s.j, n));
    if (!(s.spring.l0 > 0.0)) fail(fmt::format("spring ({}, {}) has rest length <= 0", s.i, s.j));
    if (s.group < 0 || static_cast<std::size_t>(s.group) >= d.groups.size())
      fail(fmt::format("spring ({}, {}) names no group", s.i, s.j));
  }
  if (!std::is_sorted(d.pinned.begin(), d.pinned.end()) ||
      !std::all_of(d.pinned.begin(), d.pinned.end(), particle))
    fail("pinned particles must be valid indices in increasing order");
  for (const DistanceLink& link : d.links)
    if (!particle(link.i) || !particle(link.j) || link.i == link.j)
      fail(fmt::format("link ({}, {}) does not join two particles", link.i, link.j));
}

// The ParticleForce blocks added to K and D in the network's pattern.
class AssembledBlocks final : public ParticleBlocks {
 public:
  AssembledBlocks(const BlockPattern& pattern, SpMat* K, SpMat* D)
      : pattern_(pattern), K_(K), D_(D) {}
  void add(Eigen::Index p, const Mat3& dx, const Mat3& dv) override {
    if (K_ != nullptr) pattern_.add_diagonal(*K_, p, dx);
    if (D_ != nullptr) pattern_.add_diagonal(*D_, p, dv);
  }

 private:
  const BlockPattern& pattern_;
  SpMat* K_;
  SpMat* D_;
};

// The ParticleForce blocks' share of K p.
class ProductBlocks final : public ParticleBlocks {
 public:
  ProductBlocks(CRef p, VRef out) : p_(p), out_(out) {}
  void add(Eigen::Index q, const Mat3& dx, const Mat3& /*dv*/) override {
    out_.segment<3>(3 * q) += dx * p_.segment<3>(3 * q);
  }

 private:
  CRef p_;
  VRef out_;
};

}  // namespace

SpringNetwork::SpringNetwork(Parameters p, NetworkDescription d)
    : MechanicalProblem(std::move(p)), d_(std::move(d)) {
  check_and_complete(d_);
  const Eigen::Index n = particles();
  inverse_mass_.resize(3 * n);
  Vec particle_inverse_mass(n);
  for (Eigen::Index q = 0; q < n; ++q) {
    particle_inverse_mass[q] = 1.0 / d_.masses[q];
    inverse_mass_.segment<3>(3 * q).setConstant(particle_inverse_mass[q]);
  }
  for (Eigen::Index q : d_.pinned) {
    inverse_mass_.segment<3>(3 * q).setZero();
    particle_inverse_mass[q] = 0.0;
  }
  if ((d_.masses.array() == d_.masses[0]).all()) uniform_mass_ = d_.masses[0];
  damped_ = std::any_of(d_.springs.begin(), d_.springs.end(),
                        [](const NetworkSpring& s) { return s.spring.kd > 0.0; });
  pack_springs();
  // The pattern's pairs in the kernels' order, so that packed spring s is pair s.
  std::vector<std::pair<Eigen::Index, Eigen::Index>> pairs;
  pairs.reserve(packed_.size());
  for (const PackedSpring& s : packed_) pairs.emplace_back(s.i, s.j);
  pattern_ = BlockPattern(n, pairs);
  constraints_ = NetworkConstraints(d_.links, std::move(particle_inverse_mass), d_.pinned,
                                    d_.initial_positions, d_.obstacle, d_.length_scale);
}

Vec SpringNetwork::initial_state() const {
  Vec y(2 * dofs());
  y << d_.initial_positions, d_.initial_velocities;
  return y;
}

bool SpringNetwork::velocity_dependent() const {
  return damped_ || std::any_of(particle_forces_.begin(), particle_forces_.end(),
                                [](const auto& f) { return f->velocity_dependent(); });
}

void SpringNetwork::add_particle_force(std::shared_ptr<const ParticleForce> force) {
  if (force == nullptr) throw std::invalid_argument("add_particle_force: no force");
  particle_forces_.push_back(std::move(force));
}

void SpringNetwork::pack_springs() {
  // Greedy colouring in list order: each spring takes the lowest colour neither of its
  // particles has yet. A particle of degree d has at most d colours, so a spring finds one
  // below deg(i) + deg(j) - 1 < 2 max_degree: each particle keeps that many bits.
  using Mask = std::uint64_t;
  const auto n = static_cast<std::size_t>(particles());
  std::vector<std::size_t> degree(n, 0);
  for (const NetworkSpring& s : d_.springs) {
    ++degree[static_cast<std::size_t>(s.i)];
    ++degree[static_cast<std::size_t>(s.j)];
  }
  const std::size_t max_degree = *std::max_element(degree.begin(), degree.end());
  const std::size_t words = (2 * max_degree + 63) / 64;
  std::vector<Mask> used(n * words, 0);
  std::vector<std::size_t> colour(d_.springs.size());
  std::size_t colours = 0;
  for (std::size_t s = 0; s < d_.springs.size(); ++s) {
    Mask* a = &used[static_cast<std::size_t>(d_.springs[s].i) * words];
    Mask* b = &used[static_cast<std::size_t>(d_.springs[s].j) * words];
    std::size_t w = 0;
    while (~(a[w] | b[w]) == 0) ++w;  // a free bit exists below 2 max_degree
    const auto bit = static_cast<std::size_t>(std::countr_one(a[w] | b[w]));
    a[w] |= Mask{1} << bit;
    b[w] |= Mask{1} << bit;
    colour[s] = 64 * w + bit;
    colours = std::max(colours, colour[s] + 1);
  }
  // Counting sort by colour, stable: list order within a colour.
  colour_begin_.assign(colours + 1, 0);
  for (std::size_t c : colour) ++colour_begin_[c + 1];
  for (std::size_t c = 0; c < colours; ++c) colour_begin_[c + 1] += colour_begin_[c];
  std::vector<std::size_t> next(colour_begin_.begin(), colour_begin_.end() - 1);
  packed_.resize(d_.springs.size());
  for (std::size_t s = 0; s < d_.springs.size(); ++s) {
    const NetworkSpring& ns = d_.springs[s];
    packed_[next[colour[s]]++] = {static_cast<std::int32_t>(ns.i), static_cast<std::int32_t>(ns.j),
                                  ns.spring.k(), ns.spring.kd, ns.spring.l0};
  }
}

template <class Body>
void SpringNetwork::for_each_spring(const Body& body) const {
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
void SpringNetwork::for_each_particle(const Body& body) const {
  [[maybe_unused]] const int threads = kernel_threads();
  const Eigen::Index n = particles();
#pragma omp parallel for schedule(static) \
    num_threads(threads) if (threads > 1 && packed_.size() >= kParallelSprings)
  for (Eigen::Index p = 0; p < n; ++p) body(p);
}

void SpringNetwork::eval_force(double t, CRef x, CRef v, VRef f) const {
  const double* xs = x.data();
  const double* vs = v.data();
  double* fs = f.data();
  const double* m = d_.masses.data();
  const double g = d_.g;
  for_each_particle([&](Eigen::Index p) { Vec3Map(fs + 3 * p) = Vec3(0.0, 0.0, -m[p] * g); });
  for_each_spring([&](std::size_t k) {
    const PackedSpring& s = packed_[k];
    // The notes' spring-damper force on i; the force on j is its negative.
    const Vec3 fi =
        spring_force(spring_of(s.k, s.kd, s.l0), CVec3Map(xs + 3 * s.i), CVec3Map(xs + 3 * s.j),
                     CVec3Map(vs + 3 * s.i), CVec3Map(vs + 3 * s.j));
    Vec3Map(fs + 3 * s.i) += fi;
    Vec3Map(fs + 3 * s.j) -= fi;
  });
  if (particle_terms()) {
    const double* rest = d_.rest_positions.data();
    const double anchor_ks = d_.anchor_ks;
    const Obstacle& obstacle = d_.obstacle;
    for_each_particle([&](Eigen::Index p) {
      // f -= anchor_ks (x - x_rest)
      Vec3Map fp(fs + 3 * p);
      const CVec3Map xp(xs + 3 * p);
      if (anchor_ks > 0.0) fp -= anchor_ks * (xp - CVec3Map(rest + 3 * p));
      Penetration pen;
      if (obstacle.active() && obstacle.penetrates(xp, pen))
        fp += penalty_force(d_.contact_stiffness, pen);
    });
  }
  for (const auto& force : particle_forces_) force->add_force(t, x, v, f);
}

Mat3 SpringNetwork::pair_stiffness(const PackedSpring& s, CRef x, CRef v, Stiffness kind) const {
  const Spring spring = spring_of(s.k, s.kd, s.l0);
  const Vec3 xi = x.segment<3>(3 * s.i);
  const Vec3 xj = x.segment<3>(3 * s.j);
  Mat3 B = spring_stiffness_block(spring, xi, xj, kind == Stiffness::spring_definite);
  if (kind == Stiffness::exact && s.kd > 0.0)
    B += damper_position_block(spring, xi, xj, v.segment<3>(3 * s.i), v.segment<3>(3 * s.j));
  return B;
}

bool SpringNetwork::particle_stiffness(Eigen::Index p, CRef x, Stiffness kind, Mat3& B) const {
  // d/dx of -anchor_ks (x - x_rest) is -anchor_ks I.
  B = -d_.anchor_ks * Mat3::Identity();
  bool nonzero = d_.anchor_ks > 0.0;
  Penetration pen;
  if (d_.obstacle.active() && d_.obstacle.penetrates(x.segment<3>(3 * p), pen)) {
    B += penalty_stiffness(d_.contact_stiffness, pen, kind == Stiffness::spring_definite);
    nonzero = true;
  }
  return nonzero;
}

void SpringNetwork::eval_force_jacobians(double t, CRef x, CRef v, SpMat* K, SpMat* D,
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
  if (K != nullptr && particle_terms()) {
    for_each_particle([&](Eigen::Index p) {
      Mat3 B;
      if (particle_stiffness(p, x, kind, B)) pattern_.add_diagonal(*K, p, B);
    });
  }
  if (particle_forces_.empty()) return;
  AssembledBlocks blocks(pattern_, K, D);
  for (const auto& force : particle_forces_) force->add_jacobian_blocks(t, x, v, kind, blocks);
}

void SpringNetwork::apply_stiffness(double t, CRef x, CRef v, Stiffness kind, CRef p,
                                    VRef out) const {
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
  if (particle_terms()) {
    for_each_particle([&](Eigen::Index q) {
      Mat3 B;
      if (particle_stiffness(q, x, kind, B)) Vec3Map(os + 3 * q) += B * CVec3Map(ps + 3 * q);
    });
  }
  if (particle_forces_.empty()) return;
  ProductBlocks blocks(p, out);
  for (const auto& force : particle_forces_) force->add_jacobian_blocks(t, x, v, kind, blocks);
}

std::optional<double> SpringNetwork::energy(CRef y) const {
  const Eigen::Index n = dofs();
  const auto x = y.head(n);
  const auto v = y.tail(n);
  double e = 0.0;
  if (uniform_mass_) {
    e = 0.5 * *uniform_mass_ * v.squaredNorm();
  } else {
    for (Eigen::Index p = 0; p < particles(); ++p)
      e += 0.5 * d_.masses[p] * v.segment<3>(3 * p).squaredNorm();
  }
  for (const NetworkSpring& s : d_.springs)
    e += spring_potential(s.spring, x.segment<3>(3 * s.i), x.segment<3>(3 * s.j));
  e += 0.5 * d_.anchor_ks * (x - d_.rest_positions).squaredNorm();
  Penetration pen;
  for (Eigen::Index p = 0; p < particles(); ++p) {
    e += d_.masses[p] * d_.g * x[3 * p + 2];
    if (d_.obstacle.active() && d_.obstacle.penetrates(x.segment<3>(3 * p), pen))
      e += penalty_potential(d_.contact_stiffness, pen);
  }
  for (const auto& force : particle_forces_) e += force->potential(x);
  return e;
}

std::optional<Vec> SpringNetwork::momentum(CRef y) const {
  Vec p = Vec::Zero(3);
  const auto v = y.tail(dofs());
  for (Eigen::Index q = 0; q < particles(); ++q) p += d_.masses[q] * v.segment<3>(3 * q);
  return p;
}

std::optional<double> SpringNetwork::penetration(CRef y) const {
  if (!d_.obstacle.active()) return std::nullopt;
  double deepest = 0.0;
  Penetration pen;
  for (Eigen::Index p = 0; p < particles(); ++p)
    if (d_.obstacle.penetrates(y.segment<3>(3 * p), pen)) deepest = std::max(deepest, pen.depth);
  return deepest;
}

std::optional<Problem::PenetrationLimit> SpringNetwork::penetration_limit() const {
  constexpr double fraction = 0.1;
  const Obstacle& o = d_.obstacle;
  if (o.shape() == Obstacle::Shape::sphere)
    return PenetrationLimit{fraction * o.radius(),
                            fmt::format("a tenth of the sphere radius {:g} m", o.radius())};
  if (o.shape() == Obstacle::Shape::plane)
    return PenetrationLimit{fraction * d_.size,
                            fmt::format("a tenth of {} {:g} m", d_.size_name, d_.size)};
  return std::nullopt;
}

}  // namespace odestudy
