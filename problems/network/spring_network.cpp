#include "odestudy/problems/network/spring_network.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "odestudy/problems/network/parallel.hpp"
#include "odestudy/problems/network/spring_kernels.hpp"

namespace odestudy {

namespace {

// Below this many springs a kernel runs on one thread: the fork and the barrier (a few
// microseconds) would cost more than the second core gains.
constexpr std::size_t kParallelSprings = 16384;

using spring_kernels::kChunk;
using spring_kernels::kResult;

// A spring's result (r[0 .. 2], spring_kernels.hpp) added to its particle i, or subtracted from
// its particle j: x and y in the two lanes of an SSE2 register, z alone (the compiler cannot
// pair them, not knowing that o and r do not overlap).
void add_to_particle(double* o, const double* r, bool j_side) {
#if defined(__SSE2__)
  const __m128d oxy = _mm_loadu_pd(o);
  const __m128d rxy = _mm_loadu_pd(r);
  _mm_storeu_pd(o, j_side ? _mm_sub_pd(oxy, rxy) : _mm_add_pd(oxy, rxy));
  o[2] = j_side ? o[2] - r[2] : o[2] + r[2];
#else
  for (int c = 0; c < 3; ++c) o[c] = j_side ? o[c] - r[c] : o[c] + r[c];
#endif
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
  // The pattern's pairs in list order: spring s is pair s.
  std::vector<std::pair<Eigen::Index, Eigen::Index>> pairs;
  pairs.reserve(d_.springs.size());
  for (const NetworkSpring& s : d_.springs) pairs.emplace_back(s.i, s.j);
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
  const std::size_t springs = d_.springs.size();
  if (springs > std::numeric_limits<std::uint32_t>::max() / 2)
    throw std::invalid_argument(
        fmt::format("spring network '{}': more springs than 32-bit indices hold", d_.name));
  KernelSprings& ks = kernel_springs_;
  for (auto* a : {&ks.i, &ks.j}) a->resize(springs);
  for (auto* a : {&ks.k, &ks.kd, &ks.l0}) a->resize(springs);
  const auto n = static_cast<std::size_t>(particles());
  incident_begin_.assign(n + 1, 0);
  for (std::size_t s = 0; s < springs; ++s) {
    const NetworkSpring& ns = d_.springs[s];
    ks.i[s] = static_cast<std::int32_t>(ns.i);
    ks.j[s] = static_cast<std::int32_t>(ns.j);
    ks.k[s] = ns.spring.k();
    ks.kd[s] = ns.spring.kd;
    ks.l0[s] = ns.spring.l0;
    ++incident_begin_[static_cast<std::size_t>(ns.i) + 1];
    ++incident_begin_[static_cast<std::size_t>(ns.j) + 1];
  }
  for (std::size_t p = 0; p < n; ++p) incident_begin_[p + 1] += incident_begin_[p];
  std::vector<std::size_t> next(incident_begin_.begin(), incident_begin_.end() - 1);
  incident_.resize(2 * springs);
  for (std::size_t s = 0; s < springs; ++s) {
    incident_[next[static_cast<std::size_t>(ks.i[s])]++] = static_cast<std::uint32_t>(2 * s);
    incident_[next[static_cast<std::size_t>(ks.j[s])]++] = static_cast<std::uint32_t>(2 * s + 1);
  }
  scratch_.resize(kResult * springs);
  order_blocks();
}

void SpringNetwork::order_blocks() {
  const KernelSprings& ks = kernel_springs_;
  const std::size_t springs = ks.i.size();
  const auto n = static_cast<std::size_t>(particles());
  // Block order: by the first particle that reads a spring's blocks, min(i, j), then by index.
  block_need_.assign(n, 0);
  for (std::size_t s = 0; s < springs; ++s)
    ++block_need_[static_cast<std::size_t>(std::min(ks.i[s], ks.j[s]))];
  std::uint32_t sum = 0;
  std::vector<std::uint32_t> next(n);
  for (std::size_t p = 0; p < n; ++p) {
    next[p] = sum;
    sum += block_need_[p];
    block_need_[p] = sum;
  }
  block_position_.resize(springs);
  KernelSprings& os = block_springs_;
  for (auto* a : {&os.i, &os.j}) a->resize(springs);
  for (auto* a : {&os.k, &os.kd, &os.l0}) a->resize(springs);
  for (std::size_t s = 0; s < springs; ++s) {
    const std::uint32_t at = next[static_cast<std::size_t>(std::min(ks.i[s], ks.j[s]))]++;
    block_position_[s] = at;
    os.i[at] = ks.i[s];
    os.j[at] = ks.j[s];
    os.k[at] = ks.k[s];
    os.kd[at] = ks.kd[s];
    os.l0[at] = ks.l0[s];
  }
  // Particle p reads chunks first(p) / kChunk .. (need[p] - 1) / kChunk, need being increasing:
  // a ring holding the last `slots` chunks computed has them all when slots exceeds every
  // particle's span (all chunks, without wrapping, for a list far from mesh order). A range of
  // particles from p0 starts computing at the least first() of the particles from p0.
  const std::size_t chunks = (springs + kChunk - 1) / kChunk;
  std::size_t span = 0;
  block_start_.assign(n + 1, static_cast<std::uint32_t>(springs));
  for (std::size_t p = n; p-- > 0;) {
    std::uint32_t first = block_start_[p + 1];
    if (incident_begin_[p] < incident_begin_[p + 1]) {
      std::uint32_t low = std::numeric_limits<std::uint32_t>::max();
      for (std::size_t e = incident_begin_[p]; e < incident_begin_[p + 1]; ++e)
        low = std::min(low, block_position_[incident_[e] >> 1]);
      span = std::max(span, (block_need_[p] - 1) / kChunk - low / kChunk + 1);
      first = std::min(first, low);
    }
    block_start_[p] = first;
  }
  block_slots_ = 1;
  while (block_slots_ < std::min(span, chunks)) block_slots_ *= 2;
}

spring_kernels::Springs SpringNetwork::kernel_spring_arrays() const {
  const KernelSprings& ks = kernel_springs_;
  return {ks.i.data(), ks.j.data(), ks.k.data(), ks.kd.data(), ks.l0.data()};
}

bool SpringNetwork::parallel() const {
  return kernel_threads() > 1 && kernel_springs_.i.size() >= kParallelSprings;
}

template <class Compute, class Accumulate, class Apply>
void SpringNetwork::for_each_spring(const Compute& compute, const Accumulate& accumulate,
                                    const Apply& apply) const {
  const std::size_t springs = kernel_springs_.i.size();
  if (!parallel()) {
    accumulate(std::size_t{0}, springs);
    return;
  }
  [[maybe_unused]] const int threads = kernel_threads();
  const std::size_t* begin = incident_begin_.data();
  const std::uint32_t* incident = incident_.data();
  double* scratch = scratch_.data();
  const auto n = static_cast<std::ptrdiff_t>(particles());
  const auto chunks = static_cast<std::ptrdiff_t>((springs + kChunk - 1) / kChunk);
#pragma omp parallel num_threads(threads)
  {
#pragma omp for schedule(static)
    for (std::ptrdiff_t c = 0; c < chunks; ++c) {
      const std::size_t b = static_cast<std::size_t>(c) * kChunk;
      compute(b, std::min(b + kChunk, springs), scratch + kResult * b);
    }
    // The barrier at the end of the loop: every spring's result is there.
#pragma omp for schedule(static)
    for (std::ptrdiff_t p = 0; p < n; ++p) {
      for (std::size_t e = begin[p]; e < begin[p + 1]; ++e) {
        const std::size_t s = incident[e] >> 1;
        const bool j_side = (incident[e] & 1U) != 0;
        apply(static_cast<std::int32_t>(p), s, scratch + kResult * s, j_side);
      }
    }
  }
}

template <class Body>
void SpringNetwork::for_each_particle_range(std::size_t scratch_size, std::vector<double>& scratch,
                                            const Body& body) const {
  const int ranges = parallel() ? kernel_threads() : 1;
  scratch.resize(static_cast<std::size_t>(ranges) * scratch_size);
  double* base = scratch.data();
  const Eigen::Index n = particles();
#pragma omp parallel for schedule(static) num_threads(ranges) if (ranges > 1)
  for (int r = 0; r < ranges; ++r)
    body(n * r / ranges, n * (r + 1) / ranges, base + static_cast<std::size_t>(r) * scratch_size);
}

template <class Body>
void SpringNetwork::for_each_particle(const Body& body) const {
  [[maybe_unused]] const int threads = kernel_threads();
  const Eigen::Index n = particles();
#pragma omp parallel for schedule(static) num_threads(threads) if (parallel())
  for (Eigen::Index p = 0; p < n; ++p) body(p);
}

void SpringNetwork::eval_force(double t, CRef x, CRef v, VRef f) const {
  with_chosen_threads(TimedKernel::force, kernel_springs_.i.size(), [&] {
    const double* xs = x.data();
    const double* vs = v.data();
    double* fs = f.data();
    const double* m = d_.masses.data();
    const double g = d_.g;
    const spring_kernels::Springs springs = kernel_spring_arrays();
    const spring_kernels::Kernels& kernels = spring_kernels::chosen();
    for_each_particle([&](Eigen::Index p) { Vec3Map(fs + 3 * p) = Vec3(0.0, 0.0, -m[p] * g); });
    for_each_spring(
        [&](std::size_t begin, std::size_t end, double* out) {
          // The notes' spring-damper force on i; the force on j is its negative.
          kernels.force(springs, xs, vs, begin, end, out);
        },
        [&](std::size_t begin, std::size_t end) {
          kernels.force_accumulate(springs, xs, vs, begin, end, fs);
        },
        [&](std::int32_t p, std::size_t /*s*/, const double* fi, bool j_side) {
          add_to_particle(fs + 3 * p, fi, j_side);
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
  });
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
  with_chosen_threads(TimedKernel::jacobians, kernel_springs_.i.size(), [&] {
    const double* xs = x.data();
    const double* vs = v.data();
    const KernelSprings& ks = kernel_springs_;
    // Owner computes, by block columns (the storage order of K and D): particle p writes its
    // diagonal block -sum of its springs' K_ij (in increasing spring order) and each spring's
    // block in its column, so that K and D are written once, front to back, on any number of
    // threads. Each spring's blocks are computed once (a range of particles computes those its
    // particles need, chunk by chunk in block order, into its ring, just before its first
    // particle of the spring reads them; see order_blocks). An undamped network's D stays zero.
    const bool damped = damped_ && D != nullptr;
    bool set_K = K != nullptr && pattern_.begin_refill(*K);
    bool set_D = damped && pattern_.begin_refill(*D);
    if (D != nullptr && !damped) pattern_.reset(*D);
    const std::size_t* begin = incident_begin_.data();
    const std::uint32_t* incident = incident_.data();
    const std::uint32_t* position = block_position_.data();
    const std::uint32_t* need = block_need_.data();
    const std::uint32_t* start = block_start_.data();
    const KernelSprings& os = block_springs_;
    const spring_kernels::Springs ordered{os.i.data(), os.j.data(), os.k.data(), os.kd.data(),
                                          os.l0.data()};
    const spring_kernels::BlocksChunk blocks_chunk = spring_kernels::chosen().blocks;
    const bool clamp = kind == Stiffness::spring_definite;
    const bool damper = kind == Stiffness::exact;
    const std::size_t springs = ks.i.size();
    const std::size_t mask = block_slots_ - 1;
    // A slot: K's blocks then D's of kChunk springs, entry q of spring e's at [q * kChunk + e].
    constexpr std::size_t slot_size = 18 * kChunk;
    // Does every entry set (set_K, set_D) have the pattern's row index (begin_refill)?
    std::atomic<bool> rows_match{true};
    const auto fill = [&] {
      for_each_particle_range(
          block_slots_ * slot_size, blocks_, [&](Eigen::Index p0, Eigen::Index p1, double* ring) {
            // Spring s's blocks in the ring.
            const auto blocks_of = [&](std::size_t s) {
              const std::size_t at = position[s];
              return ring + ((at / kChunk) & mask) * slot_size + at % kChunk;
            };
            std::size_t next = start[p0] / kChunk;  // the next chunk to compute
            bool same = true;
            for (Eigen::Index p = p0; p < p1; ++p) {
              for (; next * kChunk < need[p]; ++next) {
                double* slot = ring + (next & mask) * slot_size;
                const std::size_t b = next * kChunk;
                blocks_chunk(ordered, xs, vs, b, std::min(b + kChunk, springs), clamp, damper,
                             K != nullptr ? slot : nullptr, damped ? slot + 9 * kChunk : nullptr);
              }
              // The diagonal blocks sum the springs in increasing order; the blocks are then set
              // column by column in row order (set_K, set_D), else added in spring order.
              double K_pp[9] = {}, D_pp[9] = {};
              for (std::size_t e = begin[p]; e < begin[p + 1]; ++e) {
                const std::size_t s = incident[e] >> 1;
                const bool j_side = (incident[e] & 1U) != 0;
                const double* blocks = blocks_of(s);
                if (K != nullptr) {
                  const double* B = blocks;
                  for (int q = 0; q < 9; ++q) K_pp[q] -= B[q * kChunk];
                  if (!set_K) pattern_.add_column_block(*K, s, j_side, B, kChunk);
                }
                if (damped && (set_D || ks.kd[s] > 0.0)) {
                  // D_ij = kd r r^T
                  const double* B = blocks + 9 * kChunk;
                  for (int q = 0; q < 9; ++q) D_pp[q] -= B[q * kChunk];
                  if (!set_D) pattern_.add_column_block(*D, s, j_side, B, kChunk);
                }
              }
              const auto set = [&](SpMat& m, const double* diagonal, std::size_t part) {
                return pattern_.set_columns(m, p, diagonal, kChunk, [&](std::size_t s, bool) {
                  return blocks_of(s) + part;
                });
              };
              if (K != nullptr) {
                if (set_K) {
                  same &= set(*K, K_pp, 0);
                } else {
                  pattern_.set_diagonal(*K, p, K_pp);
                }
              }
              if (damped) {
                if (set_D) {
                  same &= set(*D, D_pp, 9 * kChunk);
                } else {
                  pattern_.set_diagonal(*D, p, D_pp);
                }
              }
            }
            if (!same) rows_match.store(false, std::memory_order_relaxed);
          });
    };
    fill();
    if (!rows_match.load(std::memory_order_relaxed)) {
      // K or D has another pattern with as many nonzeros a column: start again in the pattern,
      // both matrices (the one that passed its check has been added to where not set).
      if (K != nullptr) pattern_.reset(*K);
      if (damped) pattern_.reset(*D);
      set_K = set_D = false;
      fill();
    }
    if (K != nullptr && particle_terms()) {
      for_each_particle([&](Eigen::Index p) {
        Mat3 B;
        if (particle_stiffness(p, x, kind, B)) pattern_.add_diagonal(*K, p, B);
      });
    }
    if (particle_forces_.empty()) return;
    AssembledBlocks blocks(pattern_, K, D);
    for (const auto& force : particle_forces_) force->add_jacobian_blocks(t, x, v, kind, blocks);
  });
}

void SpringNetwork::apply_stiffness(double t, CRef x, CRef v, Stiffness kind, CRef p,
                                    VRef out) const {
  with_chosen_threads(TimedKernel::stiffness_product, kernel_springs_.i.size(), [&] {
    const double* xs = x.data();
    const double* vs = v.data();
    const double* ps = p.data();
    double* os = out.data();
    const spring_kernels::Springs springs = kernel_spring_arrays();
    const spring_kernels::Kernels& kernels = spring_kernels::chosen();
    const bool clamp = kind == Stiffness::spring_definite;
    const bool damper = kind == Stiffness::exact;
    for_each_particle([&](Eigen::Index q) { Vec3Map(os + 3 * q).setZero(); });
    for_each_spring(
        [&](std::size_t begin, std::size_t end, double* out) {
          // K_ii p_i + K_ij p_j = B (p_j - p_i) on i, and the negative on j.
          kernels.product(springs, xs, vs, ps, clamp, damper, begin, end, out);
        },
        [&](std::size_t begin, std::size_t end) {
          kernels.product_accumulate(springs, xs, vs, ps, clamp, damper, begin, end, os);
        },
        [&](std::int32_t q, std::size_t /*s*/, const double* d, bool j_side) {
          add_to_particle(os + 3 * q, d, j_side);
        });
    if (particle_terms()) {
      for_each_particle([&](Eigen::Index q) {
        Mat3 B;
        if (particle_stiffness(q, x, kind, B)) Vec3Map(os + 3 * q) += B * CVec3Map(ps + 3 * q);
      });
    }
    if (particle_forces_.empty()) return;
    for (const auto& force : particle_forces_) force->add_stiffness_product(t, x, v, kind, p, out);
  });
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
  return e + potential_energy(x);
}

double SpringNetwork::potential_energy(CRef x) const {
  double e = 0.0;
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

std::optional<double> SpringNetwork::potential(CRef x) const {
  // The springs' dampers, anchors, gravity and the penalty contact have the form
  // -grad U + D(x) v; a particle force only when it says so.
  for (const auto& force : particle_forces_)
    if (!force->gradient_of_potential()) return std::nullopt;
  return potential_energy(x);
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
