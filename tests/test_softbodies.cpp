// Soft bodies in contact (problems/softbodies/): the contact force inside the network's force
// evaluation conserves momentum through a collision of two free bodies, its Jacobian is the
// documented linearization (against central differences of the force with the contact set
// frozen), every integrator runs on a scene, the counters reach the run's JSON (the inverted-tet
// points against a direct count), and bad parameters exit 2.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>
#include <map>
#include <random>

#include "cli_run.hpp"
#include "mechanical_checks.hpp"
#include "odestudy/analysis/collide.hpp"
#include "odestudy/analysis/driver.hpp"
#include "odestudy/collision/box_mesh.hpp"
#include "odestudy/collision/narrow_phase.hpp"
#include "odestudy/collision/predicates.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/softbodies/softbodies.hpp"

namespace odestudy {
namespace {

using namespace odestudy::testing;
using Eigen::Index;
constexpr double kEps = std::numeric_limits<double>::epsilon();

std::unique_ptr<SoftBodies> make_scene(const std::vector<std::string>& sets) {
  Parameters p(softbodies_parameters());
  for (const auto& a : sets) {
    auto [key, value] = split_assignment(a);
    p.set(key, value);
  }
  return std::make_unique<SoftBodies>(p);
}

double work(const RunResult& r, const std::string& name) {
  for (const WorkCounter& c : r.work)
    if (c.name == name) return c.value;
  ADD_FAILURE() << "no work counter " << name;
  return 0.0;
}

// The sphere's mean velocity along x (body 0 of the pair).
double mean_vx(const SoftBodies& s, const Vec& y, std::uint32_t body) {
  const auto& b = s.contact().bodies()[body];
  const Index n = static_cast<Index>(b.mesh->vertex_count());
  double sum = 0.0, mass = 0.0;
  for (Index v = 0; v < n; ++v) {
    const Index q = b.first + v;
    sum += s.masses()[q] * y[s.dofs() + 3 * q];
    mass += s.masses()[q];
  }
  return sum / mass;
}

// Two free bodies (no pins, no gravity) colliding head on: the contact forces of every
// contact sum to zero, so the total momentum changes by round-off only. Its bound: every step
// adds h f / m to each velocity and the momentum sums N particles; by the standard summation
// bound (Higham 4.2) the momentum after a step is off by at most (N + 64) eps times the sum of
// the magnitudes involved (64 covers the terms a particle's force sums: its springs and
// contacts), here bounded by sum_i m_i |v_i| + h sum_i |f_i| per step, summed over the steps.
TEST(SoftBodies, MomentumOfTwoFreeBodiesIsConservedThroughTheCollision) {
  const auto s = make_scene({"scene=pair", "response=consistent", "gap=0.002", "speed=2"});
  const double h = 2e-4;
  const long steps = 400;  // 0.08 s: the bodies meet at 1 ms and part again
  auto integrator = make_integrator("symplectic-euler");
  const Vec y0 = s->initial_state();
  const Vec p0 = *s->momentum(y0);
  double bound = 0.0, max_drift = 0.0;
  const Index N = s->particles();
  const RunResult r =
      integrate(*s, *integrator, RunSpec{0.0, h * steps, steps}, [&](long, double, const Vec& y) {
        const Vec f = force(*s, y.head(s->dofs()), y.tail(s->dofs()));
        double scale = h * f.cwiseAbs().sum();
        for (Index q = 0; q < N; ++q)
          scale += s->masses()[q] * y.segment<3>(s->dofs() + 3 * q).cwiseAbs().sum();
        bound += (static_cast<double>(N) + 64.0) * kEps * scale;
        max_drift = std::max(max_drift, (*s->momentum(y) - p0).lpNorm<Eigen::Infinity>());
      });
  ASSERT_EQ(r.status, RunStatus::ok) << r.message;
  // The collision happened: contacts were answered and the sphere turned back.
  EXPECT_GT(work(r, "contact_penetrating_points"), 100.0);
  EXPECT_GT(mean_vx(*s, y0, 0), 0.9);
  EXPECT_LT(mean_vx(*s, r.y_final, 0), 0.0);
  EXPECT_LE(max_drift, bound);
  // The momentum changed at all only by round-off: the bodies' own momenta changed by order 1.
  EXPECT_GT(bound, 0.0);
}

// The linearization's rows (response.hpp): a block per pair of the contact's five vertices,
// df_a/dx_b = -k g_a g_b A. On a planar contact with the consistent method (a structured block
// pressed into the middle cell of a box of 3 x 3 x 1 cells, so that only the block's vertices
// penetrate, and the surface they cross is one plane whose vertex normals are all its normal) the
// penetrating vertex's force k d n is linear in the positions and its derivative is exact: the rows
// of the block's vertices equal central differences of the force for any displacement of the block,
// and for a rigid motion of the box. The box's rows, F_j = -b_j F_p, also carry the dropped term
// -(db_j) F_p, which the test adds from the barycentric coordinates at the two displaced states.
// Every function involved is at most quadratic in the displacement, so the central difference is
// exact up to round-off: each force entry sums at most 64 terms of size <= f_max, an error <= 64
// eps f_max per evaluation, (2 x 64 eps f_max) / (2 step) in the difference.
TEST(SoftBodies, ContactJacobianIsTheLinearizationAgainstCentralDifferences) {
  const double spacing = 0.02, depth = 0.03;
  const Vec3 shift(0.0037, 0.0051, -depth);
  TetMeshData block = box_tet_mesh({4, 4, 3}, Vec3(-0.04, -0.04, 0.0), Vec3(0.04, 0.04, 0.06));
  for (std::size_t v = 0; v < block.vertex_count(); ++v)
    for (int a = 0; a < 3; ++a) block.x[3 * v + a] += shift[a];
  const TetMeshData box = box_tet_mesh({3, 3, 1}, Vec3(-0.15, -0.15, -0.1), Vec3(0.15, 0.15, 0.0));
  std::vector<BodyContact::Body> bodies;
  bodies.push_back({std::make_unique<TetBody>(block), 0, false});
  const Index nb = static_cast<Index>(block.vertex_count());
  bodies.push_back({std::make_unique<TetBody>(box), nb, false});
  const double k = 2000.0;
  const BodyContact contact(std::move(bodies), {}, {ResponseMethod::consistent, k});
  const Index n = 3 * (nb + static_cast<Index>(box.vertex_count()));
  Vec x(n);
  x << Eigen::Map<const Vec>(block.x.data(), 3 * nb),
      Eigen::Map<const Vec>(box.x.data(), n - 3 * nb);
  const Vec v = Vec::Zero(n);
  const auto contact_force = [&](const Vec& at) {
    Vec f = Vec::Zero(n);
    contact.add_force(0.0, at, v, f);
    return f;
  };
  // The contacts (vertex, tet) at x, to check that the displaced states keep them.
  const auto contact_set = [&](const Vec& at) {
    std::vector<std::array<std::uint32_t, 4>> set;
    for (const ContactForce& c : contact.contacts_at(at).contacts())
      set.push_back({c.body_p, c.vertex, c.body_q, c.tet});
    return set;
  };
  const auto set0 = contact_set(x);
  ASSERT_GE(set0.size(), 25u);  // the block's lowest layer at least
  for (const ContactForce& c : contact.contacts_at(x).contacts()) {
    ASSERT_EQ(c.body_p, 0u);  // only the block penetrates
    ASSERT_TRUE(c.resolved);
    // The consistent depth is exact on a planar contact.
    EXPECT_NEAR(c.depth, -x[3 * c.vertex + 2], 64 * kEps * spacing);
  }
  const double f_max = contact_force(x).cwiseAbs().maxCoeff();
  std::mt19937 rng(7);
  const double step = 1e-7;
  for (int trial = 0; trial < 4; ++trial) {
    Vec delta = Vec::Zero(n);
    if (trial < 3) {
      delta.head(3 * nb) = uniform(3 * nb, 1.0, rng);  // the block deformed
    } else {
      for (Index q = nb; q < n / 3; ++q)
        delta.segment<3>(3 * q) = Vec3(0.3, -0.2, 1.0);  // the box moved
    }
    const Vec xp = x + step * delta, xm = x - step * delta;
    ASSERT_EQ(contact_set(xp), set0);
    ASSERT_EQ(contact_set(xm), set0);
    Vec fd = (contact_force(xp) - contact_force(xm)) / (2.0 * step);
    // The dropped term of the box's rows: -(b_j(x+) - b_j(x-)) / (2 step) F_p (the contacts are
    // copied: each contacts_at() overwrites the last one's).
    const std::vector<ContactForce> cp = contact.contacts_at(xp).contacts();
    const std::vector<ContactForce> cm = contact.contacts_at(xm).contacts();
    const std::vector<ContactForce> c0 = contact.contacts_at(x).contacts();
    for (std::size_t i = 0; i < c0.size(); ++i) {
      for (int j = 0; j < 4; ++j)
        fd.segment<3>(3 * contact.particle(1, c0[i].tet_vertices[j])) +=
            (cp[i].weights[j] - cm[i].weights[j]) / (2.0 * step) * c0[i].force;
    }
    Vec product = Vec::Zero(n);
    contact.add_stiffness_product(0.0, x, v, Stiffness::exact, delta, product);
    // Round-off of the forces, and of the displaced positions (eps |x| each) times k.
    const double tol = 64.0 * kEps * (f_max + k * x.cwiseAbs().maxCoeff()) / step;
    Index worst = 0;
    (fd - product).cwiseAbs().maxCoeff(&worst);
    EXPECT_LE((fd - product).cwiseAbs().maxCoeff(), tol)
        << "trial " << trial << " at dof " << worst << " (block dofs < " << 3 * nb << "): fd "
        << fd[worst] << ", product " << product[worst];
    // The product is nonzero where the contact acts, and its rows sum to zero (momentum).
    EXPECT_GT(product.cwiseAbs().maxCoeff(), 0.1 * k);
    Vec3 sum = Vec3::Zero();
    for (Index q = 0; q < n / 3; ++q) sum += product.segment<3>(3 * q);
    EXPECT_LE(sum.cwiseAbs().maxCoeff(), 64.0 * kEps * product.cwiseAbs().sum());
  }
  // The assembled K takes the diagonal blocks of the same linearization.
  struct Diagonal final : ParticleBlocks {
    std::vector<Mat3> blocks;
    explicit Diagonal(Index particles) : blocks(particles, Mat3::Zero()) {}
    void add(Index p, const Mat3& dx, const Mat3&) override { blocks[p] += dx; }
  } diagonal(n / 3);
  contact.add_jacobian_blocks(0.0, x, v, Stiffness::exact, diagonal);
  for (Index q = 0; q < n / 3; ++q) {
    for (int c = 0; c < 3; ++c) {
      Vec e = Vec::Zero(n);
      e[3 * q + c] = 1.0;
      Vec column = Vec::Zero(n);
      contact.add_stiffness_product(0.0, x, v, Stiffness::exact, e, column);
      EXPECT_LE((column.segment<3>(3 * q) - diagonal.blocks[q].col(c)).cwiseAbs().maxCoeff(),
                16 * kEps * k);
    }
  }
}

// Every method runs on a scene in contact from its first step (the block pressed 5 cm deep),
// the explicit ones inside their stability limit (h = 1e-4 s against 2 / omega_max of about
// 4e-4 s at spacing 3 cm, analysis/collide.hpp's bound).
TEST(SoftBodies, EveryIntegratorRunsOnThePressScene) {
  const auto s = make_scene({"scene=press", "spacing=0.03", "response=consistent"});
  for (const auto& e : integrator_registry()) {
    auto integrator = e.make(Parameters(e.options));
    if (integrator->not_applicable(*s)) continue;
    const RunResult r = integrate(*s, *integrator, RunSpec{0.0, 0.001, 10});
    EXPECT_EQ(r.status, RunStatus::ok) << e.info.name << ": " << r.message;
    EXPECT_TRUE(r.y_final.allFinite()) << e.info.name;
    EXPECT_GT(work(r, "contact_penetrating_points"), 0.0) << e.info.name;
  }
}

// The energy the consistent response creates on the U closing its arms (self-contact, the
// --quick meshes, undamped): E(0.15 s) - E(0) over E(0) (E kinetic, springs and the contact
// potential; E(0) is the impact energy, the arms' kinetic energy), velocity Verlet at h and
// h/4. Each consistent contact is a spring along its stored direction over its lifetime
// (collision/response.hpp), beginning and ending at zero force, so the contact force is minus
// the gradient of sum k max(d, 0)^2 / 2 with that potential continuously differentiable; E is
// then conserved up to velocity Verlet's error, O(h^2) at a fixed time (Hairer, Lubich, Wanner,
// "Geometric Numerical Integration", 2006, IX.8: a symplectic method of order 2 keeps a
// modified energy O(h^2) from E; the kinks at d = 0 make the potential C^1, which keeps the
// force continuous and the local error of the order the smooth case has). A force that
// switches on at a finite depth (the memoryless consistent depth, or a point in a fold of Q)
// does work of order k d^2 / 2 in one step whatever h: the gain then does not fall with h
// (before this test: 43.6 and 29.5 times the impact energy at these steps). Asserted: the
// gain falls from h to h/4 by more than 4^1.5 = 8, an order above 1.5 (theory's is 2; the
// step quantizes when each contact begins, which scatters the constant: measured 13.8, order
// 1.89), and the naive response, whose closest-feature switches are such jumps, does not fall
// by that factor.
TEST(SoftBodies, ConsistentEnergyGainOnTheUFallsWithTheStepAtVerletsOrder) {
  const auto gain = [](const char* response, long steps) {
    const auto s = make_scene(
        {"scene=self", std::string("response=") + response, "kd=0", "spacing=0.03", "speed=2"});
    auto integrator = make_integrator("velocity-verlet");
    const double e0 = *s->energy(s->initial_state());
    const RunResult r = integrate(*s, *integrator, RunSpec{0.0, 0.15, steps});
    EXPECT_EQ(r.status, RunStatus::ok) << r.message;
    EXPECT_GT(work(r, "contact_penetrating_points"), 0.0);  // the arms meet
    return (*s->energy(r.y_final) - e0) / e0;
  };
  const double coarse = gain("consistent", 740), fine = gain("consistent", 2960);
  EXPECT_GT(std::abs(coarse), 8.0 * std::abs(fine)) << coarse << " at h, " << fine << " at h/4";
  const double naive_coarse = gain("naive", 740), naive_fine = gain("naive", 2960);
  EXPECT_LT(std::abs(naive_coarse), 8.0 * std::abs(naive_fine))
      << naive_coarse << " at h, " << naive_fine << " at h/4";
}

TEST(SoftBodies, RunJsonCarriesTheContactCounters) {
  const CliOutcome o = run_cli(
      "run --problem softbodies --integrator symplectic-euler --set scene=press --set "
      "spacing=0.03 --dt 1e-4 --t-end 0.002 --json");
  ASSERT_EQ(o.code, 0) << o.err;
  const auto j = nlohmann::json::parse(o.out);
  const auto& w = j.at("work_counters");
  for (const char* name :
       {"contact_candidate_pairs", "contact_tests", "contact_penetrating_points",
        "contact_border_points", "contact_unreached_points", "contact_detection_seconds",
        "contact_response_seconds", "contact_inverted_tet_points"})
    EXPECT_TRUE(w.contains(name)) << name;
  // Pressed 5 cm deep: every one of the 20 steps answers penetrating points.
  EXPECT_GE(w.at("contact_evaluations").get<double>(), 20.0);
  EXPECT_GT(w.at("contact_penetrating_points").get<double>(), 0.0);
  EXPECT_GT(w.at("contact_border_points").get<double>(), 0.0);
  EXPECT_GE(w.at("contact_tests").get<double>(), w.at("contact_penetrating_points").get<double>());
  EXPECT_GT(j.at("max_penetration").get<double>(), 0.02);
}

// The points whose tet of the other body is inverted, counted directly: for every vertex of a
// body and every other body, the smallest tet of it that contains the vertex (the detector's
// choice), counted when its orientation is not positive (exact orient3d, response.hpp).
double direct_inverted_tet_points(const SoftBodies& s, const Vec& x) {
  const auto& bodies = s.contact().bodies();
  const auto position = [&](const BodyContact::Body& b, std::uint32_t v) {
    return Vec3(x.segment<3>(3 * (b.first + static_cast<Index>(v))));
  };
  double count = 0;
  for (const auto& p : bodies) {
    for (const auto& q : bodies) {
      if (&p == &q) continue;
      for (std::uint32_t v = 0; v < p.mesh->vertex_count(); ++v) {
        for (const auto& t : q.mesh->tets()) {
          const Tet tet{position(q, t[0]), position(q, t[1]), position(q, t[2]), position(q, t[3])};
          if (!point_in_tet(position(p, v), tet)) continue;
          count += orient3d(tet[0], tet[1], tet[2], tet[3]) <= 0;
          break;
        }
      }
    }
  }
  return count;
}

TEST(SoftBodies, InvertedTetPointsCounterEqualsADirectCount) {
  // The pressed block as set up (no tet inverted: the counter is 0, as the direct count), and
  // with one body mirrored through its own mid-plane in z: it covers the same region, every
  // one of its tets inverted, so the other body's points inside it are all in inverted tets.
  for (std::uint32_t mirrored : {~0u, 0u, 1u}) {
    const auto s = make_scene({"scene=press", "spacing=0.03", "response=consistent"});
    const Vec y0 = s->initial_state();
    Vec x = y0.head(s->dofs());
    if (mirrored != ~0u) {
      const auto& b = s->contact().bodies()[mirrored];
      const Index n = static_cast<Index>(b.mesh->vertex_count());
      double lo = HUGE_VAL, hi = -HUGE_VAL;
      for (Index v = 0; v < n; ++v) {
        lo = std::min(lo, x[3 * (b.first + v) + 2]);
        hi = std::max(hi, x[3 * (b.first + v) + 2]);
      }
      for (Index v = 0; v < n; ++v) x[3 * (b.first + v) + 2] = lo + hi - x[3 * (b.first + v) + 2];
    }
    const double expected = direct_inverted_tet_points(*s, x);
    if (mirrored == ~0u) {
      EXPECT_EQ(expected, 0.0);
    } else {
      EXPECT_GT(expected, 0.0) << "body " << mirrored << " mirrored";
    }
    force(*s, x, y0.tail(s->dofs()));  // one counted evaluation
    RunResult r;
    r.work = s->work_counters();
    ASSERT_EQ(s->work_counters().back().name, "contact_inverted_tet_points");
    EXPECT_EQ(work(r, "contact_evaluations"), 1.0);
    EXPECT_EQ(work(r, "contact_inverted_tet_points"), expected) << "body " << mirrored;
  }
}

TEST(SoftBodies, BadParametersExitTwoNamingTheValue) {
  for (const char* set : {"response=spring", "k_contact=-1", "scene=stack", "spacing=0.001",
                          "depth=0.2", "cell_size=-0.1"}) {
    const CliOutcome o = run_cli(std::string("run --problem softbodies --integrator verlet "
                                             "--dt 1e-4 --steps 1 --set ") +
                                 set);
    EXPECT_EQ(o.code, 2) << set << ": " << o.err;
    const std::string name = std::string(set).substr(0, std::string(set).find('='));
    EXPECT_NE(o.err.find(name), std::string::npos) << o.err;
  }
  // A depth within the spec's range that the scene cannot build.
  const CliOutcome o = run_cli(
      "run --problem softbodies --integrator verlet --dt 1e-4 --steps 1 --set scene=press "
      "--set depth=0.1");
  EXPECT_EQ(o.code, 2) << o.err;
  EXPECT_NE(o.err.find("depth"), std::string::npos) << o.err;
}

// odestudy collide --quick --json: one row per scene and method with the issue's fields, and
// what the README claims of them: on the pressed block (a planar contact) the consistent depth
// is exact up to round-off (a few operations on depths of 5 cm: 1e3 eps relative is far above
// their rounding) and the naive one is not. On the thin slab the naive response flips its
// direction and lets points through, the consistent one does neither (the notes' claim, which
// needs the slab resolved by the sphere's mesh: analysis/collide.cpp, README).
// collide's tunnelled points (analysis/collide.hpp) on constructed states of its --quick slab
// (9 cm thick): the sphere moved down rigidly, its lowest vertex at a height z_low. In the
// slab's lower half (z_low = -t / 4) some vertices are below the midplane but inside the slab:
// not through it, none counted. Wholly below the slab (its top vertex under the bottom face):
// every vertex is on the far side, all counted.
TEST(SoftBodies, CollideCountsTunnelledPointsOnTheSlabsFarSideOnly) {
  const double t = 0.09;
  const auto s = make_scene({"scene=slab", "spacing=0.03", "thickness=0.09", "kd=0"});
  const auto& sphere = s->contact().bodies()[0];
  const Index first = sphere.first, nv = static_cast<Index>(sphere.mesh->vertex_count());
  const Vec y0 = s->initial_state();
  double low = HUGE_VAL, high = -HUGE_VAL;
  for (Index v = 0; v < nv; ++v) {
    low = std::min(low, y0[3 * (first + v) + 2]);
    high = std::max(high, y0[3 * (first + v) + 2]);
  }
  const auto moved = [&](double z_low) {
    Vec y = y0;
    for (Index v = 0; v < nv; ++v) y[3 * (first + v) + 2] += z_low - low;
    return y;
  };
  const Vec half = moved(-0.25 * t);
  long below_midplane = 0, inside = 0;
  for (Index v = 0; v < nv; ++v) below_midplane += half[3 * (first + v) + 2] < 0.0;
  for (const ContactForce& c : s->contact().contacts_at(half.head(s->dofs())).contacts())
    inside += c.body_p == 0 && c.body_q == 1 && !c.inverted;
  ASSERT_GT(below_midplane, 0);
  EXPECT_GE(inside, below_midplane);
  EXPECT_EQ(collide_tunnelled_points(*s, half), 0);
  const Vec through = moved(-0.5 * t - 0.01 - (high - low));
  EXPECT_EQ(collide_tunnelled_points(*s, through), nv);
  EXPECT_EQ(collide_tunnelled_points(*s, y0), 0);
  // The deepest contact below the top: the lowest vertex, t / 2 + t / 4 under the undeformed
  // top (the midsurface the mean of a column's z, symmetric about 0: round-off of a few
  // t-sized terms); none before the sphere touches, none once it is wholly through.
  const auto below = collide_depth_below_top(*s, half);
  ASSERT_TRUE(below.has_value());
  EXPECT_NEAR(*below, 0.75 * t, 16 * kEps * t);
  EXPECT_FALSE(collide_depth_below_top(*s, y0).has_value());
  EXPECT_FALSE(collide_depth_below_top(*s, through).has_value());
}

// collide's parting test: the pair's bodies at their initial state close (not separating),
// with the velocities reversed they part; the U's halves likewise.
TEST(SoftBodies, CollideSeparatingIsTheSidesMovingApart) {
  for (const char* scene : {"scene=pair", "scene=self"}) {
    const auto s = make_scene({scene, "spacing=0.03", "speed=2"});
    const std::vector<char> side = collide_contact_sides(*s);
    long ones = 0;
    for (char c : side) ones += c;
    EXPECT_GT(ones, 0) << scene;
    EXPECT_LT(ones, s->particles()) << scene;
    Vec y = s->initial_state();
    EXPECT_FALSE(collide_penetrating(*s, y)) << scene;
    EXPECT_FALSE(collide_separating(*s, side, y)) << scene;
    y.tail(s->dofs()) *= -1.0;
    EXPECT_TRUE(collide_separating(*s, side, y)) << scene;
  }
}

TEST(SoftBodies, SlowCollideQuickJsonHasEveryRowAndTheExactConsistentDepth) {
  const CliOutcome o = run_cli("collide --quick --json");
  ASSERT_EQ(o.code, 0) << o.err;
  const auto j = nlohmann::json::parse(o.out);
  ASSERT_EQ(j.size(), 1u);
  const auto& rows = j.at("rows");
  ASSERT_EQ(rows.size(), 8u);
  std::map<std::string, nlohmann::json> by;
  for (const auto& r : rows) {
    for (const char* field :
         {"scene", "method", "depth_error", "direction_flips", "tunnelled_points", "force_jump",
          "energy_gain_per_bounce", "cvode_error_test_failures", "parameters"})
      EXPECT_TRUE(r.contains(field)) << field;
    EXPECT_EQ(r.at("status"), "ok") << r.dump();
    const auto& gains = r.at("energy_gain_per_bounce");
    ASSERT_EQ(gains.size(), 2u);
    EXPECT_DOUBLE_EQ(gains[1].at("dt").get<double>(), 0.5 * gains[0].at("dt").get<double>());
    // Over one bounce: measured once the bodies have parted (within 4 t_end), none for the
    // pressed block, which starts in contact.
    const double t_end = r.at("parameters").at("t_end").get<double>();
    for (const auto& g : gains) {
      if (r.at("scene") == "press") {
        EXPECT_TRUE(g.at("gain").is_null()) << r.dump();
        EXPECT_TRUE(g.at("t_parted").is_null()) << r.dump();
      } else if (!g.at("gain").is_null()) {
        EXPECT_GT(g.at("t_parted").get<double>(), 0.0) << r.dump();
        EXPECT_LE(g.at("t_parted").get<double>(), 4.0 * t_end + g.at("dt").get<double>());
      }
    }
    by[r.at("scene").get<std::string>() + "/" + r.at("method").get<std::string>()] = r;
  }
  for (const char* scene : {"pair", "slab", "press", "self"})
    for (const char* method : {"naive", "consistent"})
      EXPECT_EQ(by.count(std::string(scene) + "/" + method), 1u) << scene << " " << method;
  const double consistent = by["press/consistent"].at("depth_error").get<double>();
  const double naive = by["press/naive"].at("depth_error").get<double>();
  EXPECT_LE(consistent, 1e3 * kEps);
  EXPECT_GT(naive, 1e3 * kEps);  // not exact: beyond the same round-off bound
  // The slab is hit fast enough (8 m/s on these meshes, the sweep's window: README, "odestudy
  // collide") that the naive response's points pass the midsurface (deepest over t / 2 above 1)
  // and end on the far side; the consistent one's neither flip nor end there.
  EXPECT_GT(by["slab/naive"].at("direction_flips").get<long>(), 0);
  EXPECT_GT(by["slab/naive"].at("tunnelled_points").get<long>(), 0);
  EXPECT_GT(by["slab/naive"].at("deepest_over_half_thickness").get<double>(), 1.0);
  EXPECT_EQ(by["slab/consistent"].at("direction_flips").get<long>(), 0);
  EXPECT_EQ(by["slab/consistent"].at("tunnelled_points").get<long>(), 0);
  EXPECT_TRUE(by["pair/naive"].at("depth_error").is_null());
  EXPECT_TRUE(by["pair/naive"].at("deepest_over_half_thickness").is_null());
}

TEST(SoftBodies, CollideRejectsAnUnknownScene) {
  const CliOutcome o = run_cli("collide --scene stack");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("--scene"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("stack"), std::string::npos) << o.err;
}

// --set reaches the scene over the study's own values (the row's parameters say so), and a bad
// one exits 2 naming the flag, the parameter and what is accepted, before anything runs.
TEST(SoftBodies, CollideSetOverridesTheSceneAndRejectsBadValues) {
  const CliOutcome bad = run_cli("collide --scene slab --set thickness=9");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--set"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("thickness"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("accepted"), std::string::npos) << bad.err;
  for (const char* fixed : {"scene=pair", "response=naive"}) {
    const CliOutcome o = run_cli(std::string("collide --scene slab --set ") + fixed);
    EXPECT_EQ(o.code, 2) << fixed;
    EXPECT_NE(o.err.find("set by the study"), std::string::npos) << o.err;
  }
  // A sphere far above the slab at rest (nothing touches): quick, and the values are the set's.
  const CliOutcome o =
      run_cli("collide --quick --json --scene slab --set speed=0 --set gap=0.2 --set kd=0.5");
  ASSERT_EQ(o.code, 0) << o.err;
  const auto rows = nlohmann::json::parse(o.out).at("rows");
  ASSERT_EQ(rows.size(), 2u);
  for (const auto& r : rows) {
    EXPECT_EQ(r.at("parameters").at("speed"), "0") << r.dump();
    EXPECT_EQ(r.at("parameters").at("gap"), "0.2") << r.dump();
    EXPECT_EQ(r.at("parameters").at("kd"), "0.5") << r.dump();
    EXPECT_EQ(r.at("parameters").at("thickness"), "0.09") << r.dump();  // 3 x spacing 3 cm
    EXPECT_EQ(r.at("direction_flips"), 0);
    EXPECT_EQ(r.at("tunnelled_points"), 0);
  }
}

// collide --sweep: one velocity Verlet run per grid point and method over the slab, the product
// of the axes with the last one fastest, each row the plain run's (the same fields as
// `collide --scene slab --set ...` for that point, no energy gains, no CVODE). At 2 m/s no
// sphere vertex of either response passes the slab's midsurface (deepest over t / 2 below 1)
// and nothing flips; at 8 m/s (the collide row's speed) the naive one's pass it, flip and end
// on the far side, the consistent one's neither flip nor end there (README, "odestudy
// collide": the sweep).
TEST(SoftBodies, CollideSweepRunsTheGridAsThePlainRows) {
  const CliOutcome o = run_cli("collide --quick --json --sweep speed=2,8 --sweep k_contact=3000");
  ASSERT_EQ(o.code, 0) << o.err;
  const auto j = nlohmann::json::parse(o.out);
  EXPECT_EQ(
      j.at("sweep"),
      nlohmann::json::parse(
          R"([{"name": "speed", "values": ["2", "8"]}, {"name": "k_contact", "values": ["3000"]}])"));
  const auto& rows = j.at("rows");
  ASSERT_EQ(rows.size(), 4u);
  const char* speeds[] = {"2", "2", "8", "8"};
  const char* methods[] = {"naive", "consistent", "naive", "consistent"};
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    EXPECT_EQ(r.at("scene"), "slab");
    EXPECT_EQ(r.at("method"), methods[i]);
    EXPECT_EQ(r.at("parameters").at("speed"), speeds[i]);
    EXPECT_EQ(r.at("parameters").at("k_contact"), "3000");
    EXPECT_EQ(r.at("status"), "ok") << r.dump();
    EXPECT_FALSE(r.contains("energy_gain_per_bounce"));
    EXPECT_FALSE(r.contains("cvode_error_test_failures"));
  }
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_LT(rows[i].at("deepest_over_half_thickness").get<double>(), 1.0) << rows[i].dump();
    EXPECT_EQ(rows[i].at("direction_flips"), 0) << rows[i].dump();
  }
  EXPECT_GT(rows[2].at("deepest_over_half_thickness").get<double>(), 1.0);
  EXPECT_GT(rows[2].at("direction_flips").get<long>(), 0);
  EXPECT_GT(rows[2].at("tunnelled_points").get<long>(), 0);
  EXPECT_EQ(rows[3].at("direction_flips"), 0);
  EXPECT_EQ(rows[3].at("tunnelled_points"), 0);
  // A point of the grid is the plain row with that --set (at rest far above: no contact, quick).
  const CliOutcome plain =
      run_cli("collide --quick --json --scene slab --set gap=0.2 --set speed=0");
  const CliOutcome swept = run_cli("collide --quick --json --set gap=0.2 --sweep speed=0");
  ASSERT_EQ(plain.code, 0) << plain.err;
  ASSERT_EQ(swept.code, 0) << swept.err;
  const auto a = nlohmann::json::parse(plain.out).at("rows"),
             b = nlohmann::json::parse(swept.out).at("rows");
  ASSERT_EQ(a.size(), 2u);
  ASSERT_EQ(b.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i)
    for (const char* field :
         {"scene", "method", "depth_error", "direction_flips", "tunnelled_points",
          "deepest_over_half_thickness", "force_jump", "status", "parameters"})
      EXPECT_EQ(a[i].at(field), b[i].at(field)) << field;
}

// Bad --sweep input exits 2 with one line naming the flag, the value and what is accepted.
TEST(SoftBodies, CollideSweepRejectsBadInput) {
  struct Case {
    const char* args;
    const char* names;
  };
  for (const Case& c : {Case{"--sweep speed", "speed"}, Case{"--sweep speed=1,,2", "speed=1,,2"},
                        Case{"--sweep speed=1 --sweep speed=2", "swept twice"},
                        Case{"--sweep speed=1 --set speed=2", "also set by --set"},
                        Case{"--sweep thickness=0.03,9", "thickness"},
                        Case{"--sweep response=naive", "set by the study"},
                        Case{"--sweep speed=1 --cut x.json", "--cut"}}) {
    const CliOutcome o = run_cli(std::string("collide --quick ") + c.args);
    EXPECT_EQ(o.code, 2) << c.args;
    EXPECT_NE(o.err.find(c.names), std::string::npos) << c.args << ": " << o.err;
    EXPECT_NE(o.err.find("accepted"), std::string::npos) << c.args << ": " << o.err;
    EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1) << c.args << ": " << o.err;
  }
}

}  // namespace
}  // namespace odestudy
