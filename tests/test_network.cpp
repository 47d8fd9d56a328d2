// The spring network on a description that is no grid: particles at jittered lattice points
// with masses of their own, springs of mixed laws, stiffnesses and dampers between near
// pairs, anchors, a sphere, and a particle held at a target (the particle-force extension).
// K and D against finite differences, the energy's gradient, the matrix-free product, the
// fixed pattern, a hub of 70 springs, rejected descriptions, momentum, and the
// implicit solvers (CG and CVODE's dense, KLU and Krylov paths) on it.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include "mechanical_checks.hpp"
#include "odestudy/analysis/norms.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/sundials/cvode.hpp"
#include "odestudy/problems/network/spring_network.hpp"

namespace odestudy {

const IntegratorEntry& cvode_bdf_entry();

namespace {

using namespace odestudy::testing;  // uniform, force, finite_difference_jacobian, max_abs

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kSpacing = 0.1;

// 3 x 3 x 2 lattice points of spacing 0.1 m moved by up to a fifth of it; every pair closer
// than 1.5 spacings is a spring ("near" below 1.2 spacings, "far" above), with ks in
// [50, 200] N/m, kd in [0, 0.5] N s/m (kd = 0 when `damped` is false) and the two laws in
// turn; masses in [5, 20] g.
NetworkDescription irregular(unsigned seed, bool damped = true) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  NetworkDescription d;
  d.name = "irregular";
  d.default_t_end = 0.05;
  const Eigen::Index n = 18;
  d.rest_positions.resize(3 * n);
  for (Eigen::Index p = 0; p < n; ++p)
    d.rest_positions.segment<3>(3 * p) =
        kSpacing * Vec3(static_cast<double>(p % 3), static_cast<double>((p / 3) % 3),
                        static_cast<double>(p / 9));
  d.rest_positions += uniform(3 * n, 0.2 * kSpacing, rng);
  d.masses = 0.005 + 0.015 * Vec::NullaryExpr(n, [&] { return u(rng); }).array();
  d.groups = {"near", "far"};
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j) {
      const double L =
          (d.rest_positions.segment<3>(3 * j) - d.rest_positions.segment<3>(3 * i)).norm();
      if (L >= 1.5 * kSpacing) continue;
      const SpringLaw law = d.springs.size() % 2 == 0 ? SpringLaw::absolute : SpringLaw::strain;
      const double ks = (50.0 + 150.0 * u(rng)) * (law == SpringLaw::strain ? L : 1.0);
      const double kd = damped ? 0.5 * u(rng) : 0.0;
      d.springs.push_back({i, j, Spring{ks, kd, L, law}, L < 1.2 * kSpacing ? 0 : 1});
    }
  d.length_scale = kSpacing;
  d.size = 2.0 * kSpacing;
  d.size_name = "the lattice size";
  return d;
}

// The irregular network with anchors, gravity, a sphere below particle 4 and particle 13 held
// at a target by a spring with damper, deformed so that particle 4 lies inside the sphere.
struct Scene {
  std::unique_ptr<SpringNetwork> network;
  std::shared_ptr<TargetSpring> drag = std::make_shared<TargetSpring>(300.0, 0.2);
  Vec x, v;
  explicit Scene(unsigned seed, bool damped = true) {
    NetworkDescription d = irregular(seed, damped);
    d.g = 9.81;
    d.anchor_ks = 20.0;
    const Vec3 below = d.rest_positions.segment<3>(3 * 4);
    d.obstacle = Obstacle::sphere(below - Vec3(0.0, 0.0, 0.32), 0.3);
    d.contact_stiffness = 1e4;
    d.pinned = {0};
    network = std::make_unique<SpringNetwork>(Parameters(), d);
    drag->hold(13, d.rest_positions.segment<3>(3 * 13) + Vec3(0.02, -0.01, 0.03));
    network->add_particle_force(drag);
    std::mt19937 rng(seed + 1);
    x = d.rest_positions + uniform(network->dofs(), 0.1 * kSpacing, rng);
    x[3 * 4 + 2] = below.z() - 0.05;  // 0.03 m deep
    v = uniform(network->dofs(), 1.0, rng);
  }
};

TEST(SpringNetwork, SceneExercisesEveryTerm) {
  const Scene s(1);
  Penetration pen;
  EXPECT_TRUE(s.network->obstacle().penetrates(s.x.segment<3>(12), pen));
  EXPECT_GT(pen.depth, 0.02);
  EXPECT_GT(s.network->springs().size(), 60u);
  const Vec& m = s.network->masses();
  EXPECT_GT(m.maxCoeff(), 1.5 * m.minCoeff()) << "the masses must differ";
  EXPECT_EQ(s.network->inverse_mass().segment<3>(0), Vec3::Zero()) << "particle 0 is pinned";
  for (Eigen::Index p = 1; p < 18; ++p)
    EXPECT_EQ(s.network->inverse_mass()[3 * p + 1], 1.0 / m[p]) << p;
}

// The step choices and tolerance of the cloth's test (tests/test_cloth.cpp): central
// differences at e = 1e-6 of the length scale err below 1e-9 of |K|; the force is affine in v.
TEST(SpringNetwork, ExactStiffnessAndDampingMatchFiniteDifferences) {
  const Scene s(2);
  SpMat K, D;
  ASSERT_TRUE(s.network->force_jacobians(0.0, s.x, s.v, &K, &D, Stiffness::exact));
  const Eigen::MatrixXd K_fd = finite_difference_jacobian(*s.network, s.x, s.v, true, 1e-7);
  const Eigen::MatrixXd D_fd = finite_difference_jacobian(*s.network, s.x, s.v, false, 0.01);
  EXPECT_LE(max_abs(Eigen::MatrixXd(K) - K_fd), 1e-6 * max_abs(K_fd));
  EXPECT_LE(max_abs(Eigen::MatrixXd(D) - D_fd), 1e-6 * max_abs(D_fd));
  // The particle force's blocks are in: without it, K and D differ at particle 13 by -ks I
  // and -kd I.
  const Scene free_scene(2);
  free_scene.drag->release();
  SpMat K0, D0;
  free_scene.network->force_jacobians(0.0, s.x, s.v, &K0, &D0, Stiffness::exact);
  Eigen::MatrixXd dK = Eigen::MatrixXd(K) - Eigen::MatrixXd(K0);
  Eigen::MatrixXd dD = Eigen::MatrixXd(D) - Eigen::MatrixXd(D0);
  // (B + b) - B rounds to b within an ulp of the larger of |B + b| and |B|.
  const auto ulp_of = [](const SpMat& M) { return 2.0 * kEps * max_abs(Eigen::MatrixXd(M)); };
  EXPECT_LE(max_abs(dK.block<3, 3>(39, 39) + 300.0 * Mat3::Identity()), ulp_of(K));
  EXPECT_LE(max_abs(dD.block<3, 3>(39, 39) + 0.2 * Mat3::Identity()), ulp_of(D));
  dK.block<3, 3>(39, 39).setZero();
  dD.block<3, 3>(39, 39).setZero();
  EXPECT_EQ(max_abs(dK), 0.0);
  EXPECT_EQ(max_abs(dD), 0.0);
}

TEST(SpringNetwork, EnergyIsKineticPlusThePotentialWhoseGradientIsMinusTheForce) {
  // At rest length and without external forces the energy is the kinetic energy with each
  // particle's own mass, summed over 18 particles (rounding below 18 eps of it).
  const SpringNetwork bare(Parameters(), irregular(3));
  const Scene s(3, /*damped=*/false);
  const Eigen::Index n = s.network->dofs();
  Vec y(2 * n);
  y << bare.rest_positions(), s.v;
  double kinetic = 0.0;
  for (Eigen::Index p = 0; p < 18; ++p)
    kinetic += 0.5 * bare.masses()[p] * s.v.segment<3>(3 * p).squaredNorm();
  EXPECT_NEAR(*bare.energy(y), kinetic, 18 * kEps * kinetic);
  // Momentum sum m_p v_p.
  Vec3 P = Vec3::Zero();
  for (Eigen::Index p = 0; p < 18; ++p) P += bare.masses()[p] * s.v.segment<3>(3 * p);
  EXPECT_LE((*bare.momentum(y) - P).norm(), 18 * kEps * P.norm());
  // f = -grad U with every term: springs, gravity, anchors, contact and the drag spring (its
  // damper aside: v = 0 here).
  Vec y_still(2 * n);
  y_still << s.x, Vec::Zero(n);
  const Vec f = force(*s.network, s.x, Vec::Zero(n));
  const double e = 1e-7;
  Vec gradient(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    Vec yp = y_still, ym = y_still;
    yp[k] += e;
    ym[k] -= e;
    gradient[k] = (*s.network->energy(yp) - *s.network->energy(ym)) / (2.0 * e);
  }
  EXPECT_LE((f + gradient).cwiseAbs().maxCoeff(), 1e-6 * f.cwiseAbs().maxCoeff());
}

TEST(SpringNetwork, MatrixFreeProductAndRefillKeepTheFixedPattern) {
  const Scene first(4), second(5);
  const SpringNetwork& s = *first.network;
  std::mt19937 rng(6);
  const Vec p = uniform(s.dofs(), 1.0, rng);
  SpMat K, D;
  for (Stiffness kind : {Stiffness::exact, Stiffness::spring, Stiffness::spring_definite}) {
    s.force_jacobians(0.0, first.x, first.v, &K, &D, kind);
    EXPECT_EQ(K.nonZeros(), s.stiffness_pattern().nonZeros());
    const Vec assembled = K * p;
    Vec matrix_free(s.dofs());
    s.apply_stiffness(0.0, first.x, first.v, kind, p, matrix_free);
    EXPECT_LE((matrix_free - assembled).cwiseAbs().maxCoeff(),
              1e-13 * assembled.cwiseAbs().maxCoeff())
        << static_cast<int>(kind);
  }
  // Another state, the particle force moved to another particle: refilled in place.
  const double* values = K.valuePtr();
  first.drag->hold(7, Vec3(0.1, 0.1, 0.1));
  s.force_jacobians(0.0, second.x, second.v, &K, &D, Stiffness::exact);
  EXPECT_EQ(K.valuePtr(), values);
  SpMat K_fresh;
  s.force_jacobians(0.0, second.x, second.v, &K_fresh, nullptr, Stiffness::exact);
  EXPECT_EQ(max_abs(Eigen::MatrixXd(K) - Eigen::MatrixXd(K_fresh)), 0.0);
}

// A star of 70 springs around one particle: the hub's force is the plain sum of the springs'
// forces.
TEST(SpringNetwork, HubOfSeventySpringsSumsTheirForces) {
  constexpr Eigen::Index kLeaves = 70;
  NetworkDescription d;
  d.name = "star";
  d.rest_positions = Vec::Zero(3 * (kLeaves + 1));
  d.masses = Vec::Ones(kLeaves + 1);
  d.groups = {"spoke"};
  for (Eigen::Index k = 1; k <= kLeaves; ++k) {
    const double angle = 2.0 * 3.141592653589793 * static_cast<double>(k) / kLeaves;
    d.rest_positions.segment<3>(3 * k) = Vec3(std::cos(angle), std::sin(angle), 0.0);
    d.springs.push_back({0, k, Spring{10.0 + static_cast<double>(k), 0.1, 0.9}, 0});
  }
  const SpringNetwork star(Parameters(), d);
  const Vec x = d.rest_positions;
  std::mt19937 rng(8);
  const Vec v = uniform(x.size(), 1.0, rng);
  Vec expected = Vec::Zero(x.size());
  double magnitude = 0.0;
  for (const NetworkSpring& s : star.springs()) {
    const Vec3 fi = spring_force(s.spring, x.segment<3>(3 * s.i), x.segment<3>(3 * s.j),
                                 v.segment<3>(3 * s.i), v.segment<3>(3 * s.j));
    expected.segment<3>(3 * s.i) += fi;
    expected.segment<3>(3 * s.j) -= fi;
    magnitude += fi.cwiseAbs().sum();
  }
  // The hub sums 70 terms in another order: at most 70 eps of their magnitudes.
  EXPECT_LE((force(star, x, v) - expected).cwiseAbs().maxCoeff(), kLeaves * kEps * magnitude);
}

TEST(SpringNetwork, InconsistentDescriptionsAreRefused) {
  const std::vector<std::pair<std::string, std::function<void(NetworkDescription&)>>> bad = {
      {"no particles", [](NetworkDescription& d) { d.masses.resize(0); }},
      {"rest_positions", [](NetworkDescription& d) { d.rest_positions.conservativeResize(9); }},
      {"initial_positions", [](NetworkDescription& d) { d.initial_velocities = Vec::Zero(3); }},
      {"mass", [](NetworkDescription& d) { d.masses[3] = 0.0; }},
      {"does not join", [](NetworkDescription& d) { d.springs[2].j = 18; }},
      {"does not join", [](NetworkDescription& d) { d.springs[2].j = d.springs[2].i; }},
      {"rest length", [](NetworkDescription& d) { d.springs[1].spring.l0 = 0.0; }},
      {"group", [](NetworkDescription& d) { d.springs[1].group = 2; }},
      {"pinned",
       [](NetworkDescription& d) {
         d.pinned = {5, 2};
       }},
      {"pinned", [](NetworkDescription& d) { d.pinned = {18}; }},
      {"link",
       [](NetworkDescription& d) {
         d.links = {{0, 40, 0.1}};
       }},
  };
  for (const auto& [what, spoil] : bad) {
    NetworkDescription d = irregular(9);
    spoil(d);
    try {
      SpringNetwork network(Parameters(), d);
      ADD_FAILURE() << "accepted a description with a bad " << what;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  }
}

TEST(SpringNetwork, VelocityDependenceFollowsDampersAndParticleForces) {
  SpringNetwork undamped(Parameters(), irregular(10, false));
  EXPECT_FALSE(undamped.velocity_dependent());
  undamped.add_particle_force(std::make_shared<TargetSpring>(100.0, 0.0));
  EXPECT_FALSE(undamped.velocity_dependent());
  undamped.add_particle_force(std::make_shared<TargetSpring>(100.0, 1.0));
  EXPECT_TRUE(undamped.velocity_dependent());
  EXPECT_TRUE(SpringNetwork(Parameters(), irregular(10, true)).velocity_dependent());
}

// A free network (no pins, gravity, anchors, contact or particle forces): symplectic Euler
// keeps the momentum to rounding. Per step the computed m_p (v_p + h f_p / m_p) errs by a few
// eps |m_p v_p| + |h f_p|, f_p a sum of at most max_degree spring forces, and the momentum
// sums 18 particles: the test allows 4 (18 + max_degree + 3) eps times sum |m v| + h sum |f_s|
// per step.
TEST(SpringNetwork, FreeNetworkKeepsItsMomentumUnderSymplecticEuler) {
  const SpringNetwork network(Parameters(), irregular(11));
  const Eigen::Index n = network.dofs();
  std::vector<int> degree(18, 0);
  for (const NetworkSpring& s : network.springs()) ++degree[s.i], ++degree[s.j];
  const int max_degree = *std::max_element(degree.begin(), degree.end());
  std::mt19937 rng(12);
  Vec y = network.initial_state();
  y.tail(n) = uniform(n, 0.5, rng);
  const Vec3 P0 = *network.momentum(y);
  const IntegratorEntry& entry = *find_integrator("symplectic-euler");
  auto method = entry.make(Parameters(entry.options));
  method->init(network, 0.0, y);
  const double h = 1e-4;
  double allowed = 0.0, worst = 0.0;
  StepStats stats;
  for (long k = 0; k < 200; ++k) {
    double scale = 0.0;
    for (Eigen::Index p = 0; p < 18; ++p)
      scale += network.masses()[p] * y.segment<3>(n + 3 * p).cwiseAbs().sum();
    for (const NetworkSpring& s : network.springs())
      scale += 2.0 * h *
               spring_force(s.spring, y.segment<3>(3 * s.i), y.segment<3>(3 * s.j),
                            y.segment<3>(n + 3 * s.i), y.segment<3>(n + 3 * s.j))
                   .cwiseAbs()
                   .sum();
    allowed += 4.0 * (18 + max_degree + 3) * kEps * scale;
    ASSERT_EQ(method->step(network, static_cast<double>(k) * h, h, y, stats), StepStatus::ok);
    worst = std::max(worst, (*network.momentum(y) - P0).cwiseAbs().maxCoeff());
  }
  EXPECT_LE(worst, allowed);
  EXPECT_GT((y.head(n) - network.rest_positions()).norm(), 1e-3) << "it must deform";
}

// The CG methods run on the network, matrix-free and assembled alike. Both solve each step's
// system to cg_tol = 1e-12 (Jacobi on diag(A) or on diag(M)), so their velocities differ by at
// most kappa(A) cg_tol |v| a step, kappa(A) <= 1 + h^2 |K| / min m < 5 here: after 50 steps
// far below 1e-9.
TEST(SpringNetwork, ImplicitCgMethodsRunOnTheNetwork) {
  const Scene s(13);
  const Eigen::Index n = s.network->dofs();
  Vec y0(2 * n);
  y0 << s.network->rest_positions(), Vec::Zero(n);
  for (const char* name : {"implicit-euler-cg", "baraff-witkin"}) {
    Vec results[2];
    for (int matrix_free = 0; matrix_free < 2; ++matrix_free) {
      const IntegratorEntry& entry = *find_integrator(name);
      Parameters o(entry.options);
      o.set("matrix_free", matrix_free ? "true" : "false");
      o.set("solver", "jacobi");  // the same CG, assembled or not
      o.set("cg_tol", "1e-12");
      auto m = entry.make(o);
      ASSERT_FALSE(m->not_applicable(*s.network).has_value()) << name;
      Vec y = y0;
      m->init(*s.network, 0.0, y);
      StepStats stats;
      for (long k = 0; k < 50; ++k)
        ASSERT_EQ(m->step(*s.network, 1e-3 * static_cast<double>(k), 1e-3, y, stats),
                  StepStatus::ok)
            << name << " " << stats.message;
      EXPECT_GT(stats.linear_iterations, 0) << name;
      results[matrix_free] = y;
    }
    EXPECT_LT(mixed_error(results[0], results[1]), 1e-9) << name;
  }
}

// CVODE's analytic-Jacobian paths on a network that is no grid: dense LU and KLU take the
// same steps to round-off (the test of tests/test_sundials.cpp), and KLU and GMRES (with the
// analytic J v) meet the tolerance against an rtol-1e-13 run, within the factor 1000 of the
// other CVODE tests.
TEST(SpringNetwork, CvodeLinearSolversWithTheAnalyticJacobian) {
  const Scene s(14);
  const SpringNetwork& p = *s.network;
  const auto run = [&](const std::vector<std::pair<std::string, std::string>>& settings,
                       CvodeCounters* counters) {
    Parameters o(cvode_bdf_entry().options);
    for (const auto& [name, value] : settings) o.set(name, value);
    auto m = cvode_bdf_entry().make(o);
    Vec y = p.initial_state();
    m->init(p, 0.0, y);
    StepStats stats;
    p.reset_counters();
    EXPECT_EQ(m->step(p, 0.0, p.default_t_end(), y, stats), StepStatus::ok) << stats.message;
    if (counters != nullptr) *counters = dynamic_cast<CvodeIntegrator&>(*m).solver_counters();
    return y;
  };
  const Vec reference = run({{"rtol", "1e-13"}, {"atol", "1e-13"}}, nullptr);
  CvodeCounters dense, klu;
  const Vec y_dense = run({{"rtol", "1e-9"}, {"atol", "1e-9"}, {"linear_solver", "dense"}}, &dense);
  const Vec y_klu = run({{"rtol", "1e-9"}, {"atol", "1e-9"}, {"linear_solver", "klu"}}, &klu);
  EXPECT_GT(p.counters().jacobian, 0) << "KLU must use the analytic Jacobian";
  EXPECT_EQ(dense.steps, klu.steps);
  EXPECT_EQ(dense.newton_iterations, klu.newton_iterations);
  EXPECT_LT(mixed_error(y_dense, y_klu), 1e-10);
  EXPECT_LT(mixed_error(y_klu, reference), 1000 * 1e-9);
  CvodeCounters gmres;
  const Vec y_gmres = run({{"rtol", "1e-9"}, {"atol", "1e-9"}, {"linear_solver", "spgmr"}}, &gmres);
  EXPECT_GT(gmres.linear_iterations, 0);
  EXPECT_GT(gmres.jtimes_setups, 0) << "GMRES must use the analytic J v";
  EXPECT_LT(mixed_error(y_gmres, reference), 1000 * 1e-9);
}

// preconditioner=cholmod: GMRES on CVODE's Newton systems, right-preconditioned by the
// factorized velocity block M - gamma D - gamma^2 K (the definite K): the same solution as the
// other linear solvers, factorizations counted, and fewer GMRES iterations than without it
// (measured on this scene, with a pin, anchors, a contact and a held particle).
TEST(SpringNetwork, CvodeGmresPreconditionedByTheVelocityBlock) {
  const Scene s(14);
  const SpringNetwork& p = *s.network;
  const auto run = [&](const std::vector<std::pair<std::string, std::string>>& settings,
                       CvodeCounters& counters, StepStats& stats) {
    Parameters o(cvode_bdf_entry().options);
    for (const auto& [name, value] : settings) o.set(name, value);
    auto m = cvode_bdf_entry().make(o);
    Vec y = p.initial_state();
    m->init(p, 0.0, y);
    EXPECT_EQ(m->step(p, 0.0, p.default_t_end(), y, stats), StepStatus::ok) << stats.message;
    counters = dynamic_cast<CvodeIntegrator&>(*m).solver_counters();
    return y;
  };
  CvodeCounters reference_counters, plain, preconditioned;
  StepStats reference_stats, plain_stats, preconditioned_stats;
  const Vec reference =
      run({{"rtol", "1e-13"}, {"atol", "1e-13"}}, reference_counters, reference_stats);
  const std::vector<std::pair<std::string, std::string>> gmres = {
      {"rtol", "1e-6"}, {"atol", "1e-6"}, {"linear_solver", "spgmr"}};
  const Vec y_plain = run(gmres, plain, plain_stats);
  auto with_preconditioner = gmres;
  with_preconditioner.emplace_back("preconditioner", "cholmod");
  const Vec y_preconditioned = run(with_preconditioner, preconditioned, preconditioned_stats);
  EXPECT_LT(mixed_error(y_preconditioned, reference), 1000 * 1e-6);
  EXPECT_LT(mixed_error(y_plain, reference), 1000 * 1e-6);
  EXPECT_EQ(plain_stats.factorizations, 0);
  // One factorization per setup of CVODE's linear solver.
  EXPECT_EQ(preconditioned_stats.factorizations, preconditioned.linear_setups);
  EXPECT_GT(preconditioned.linear_setups, 0);
  EXPECT_LT(preconditioned.linear_iterations, plain.linear_iterations)
      << preconditioned.linear_iterations << " GMRES iterations preconditioned against "
      << plain.linear_iterations << " without";
  // What the option accepts: GMRES only.
  Parameters klu(cvode_bdf_entry().options);
  klu.set("linear_solver", "klu");
  klu.set("preconditioner", "cholmod");
  EXPECT_THROW((void)cvode_bdf_entry().make(klu), InvalidParameter);
}

}  // namespace
}  // namespace odestudy
