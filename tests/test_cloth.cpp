// The cloth problem: grid, parameters, forces against their energy, K and D against finite
// differences, the in-place refill of the sparse pattern, the matrix-free product, the
// constraints' projection, and the stability numbers its header states.
#include <gtest/gtest.h>

// GCC 12 flags the products inside Eigen 3.4's tridiagonalization (SelfAdjointEigenSolver)
// with a false -Wmaybe-uninitialized; silenced for Eigen's headers only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#pragma GCC diagnostic pop

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "mechanical_checks.hpp"
#include "odestudy/problems/cloth/cloth.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

using namespace odestudy::testing;  // uniform, force, finite_difference_jacobian, max_abs

constexpr double kEps = std::numeric_limits<double>::epsilon();

std::unique_ptr<Cloth> make_cloth(const std::vector<std::string>& assignments) {
  Parameters p(cloth_entry().parameters);
  for (const auto& a : assignments) {
    auto [key, value] = split_assignment(a);
    p.set(key, value);
  }
  return std::make_unique<Cloth>(p);
}

// The rest grid moved by up to `amplitude` spacings in every coordinate.
Vec deformed(const Cloth& c, double amplitude, std::mt19937& rng) {
  return c.rest_positions() + uniform(c.dofs(), amplitude * c.spacing(), rng);
}

// A small cloth with dampers, anchors and a sphere below it, deformed so that its four
// middle particles lie well inside the sphere (depth ~0.04 m; the others stay > 0.1 m out).
struct ContactScene {
  std::unique_ptr<Cloth> cloth;
  Vec x, v;
  explicit ContactScene(unsigned seed, std::vector<std::string> sets = {}) {
    for (const char* s : {"n=4", "kd=2", "anchor_ks=50", "obstacle=sphere", "sphere_z=-0.35",
                          "sphere_radius=0.3", "pinned=none"})
      sets.insert(sets.begin(), s);  // later assignments override these
    cloth = make_cloth(sets);
    std::mt19937 rng(seed);
    x = deformed(*cloth, 0.1, rng);
    for (Eigen::Index i = 1; i <= 2; ++i)
      for (Eigen::Index j = 1; j <= 2; ++j) x[3 * grid_index(4, i, j) + 2] = -0.25;
    v = uniform(cloth->dofs(), 1.0, rng);
  }
  int penetrating() const {
    int count = 0;
    Penetration pen;
    for (Eigen::Index p = 0; p < 16; ++p)
      count += cloth->obstacle().penetrates(x.segment<3>(3 * p), pen);
    return count;
  }
};

TEST(ClothGrid, SpringsPositionsAndMassesFollowTheSpec) {
  auto c = make_cloth({"n=5", "size=2", "mass=5"});
  const double s = 0.5;
  EXPECT_EQ(c->dofs(), 75);
  EXPECT_DOUBLE_EQ(c->spacing(), s);
  EXPECT_DOUBLE_EQ(c->particle_mass(), 0.2);
  int counts[3] = {0, 0, 0};
  const double rest[3] = {s, std::sqrt(2.0) * s, 2.0 * s};
  for (const NetworkSpring& sp : c->springs()) {
    ++counts[sp.group];
    EXPECT_NEAR(sp.spring.l0, rest[sp.group], 1e-15);
  }
  EXPECT_EQ(counts[0], 2 * 5 * 4);  // structural 2 n (n-1)
  EXPECT_EQ(counts[1], 2 * 4 * 4);  // shear 2 (n-1)^2
  EXPECT_EQ(counts[2], 2 * 5 * 3);  // bend 2 n (n-2)
  // Particle (i, j) = p = i + n j starts at (i s, j s, 0), at rest.
  const Vec y = c->initial_state();
  EXPECT_DOUBLE_EQ(y[3 * grid_index(5, 3, 1)], 3 * s);
  EXPECT_DOUBLE_EQ(y[3 * grid_index(5, 3, 1) + 1], 1 * s);
  EXPECT_EQ(y.tail(75).norm(), 0.0);
  // Unstressed: the force at rest is gravity alone, the energy zero (z = 0).
  Vec expected = Vec::Zero(75);
  for (int p = 0; p < 25; ++p) expected[3 * p + 2] = -0.2 * 9.81;
  EXPECT_LE((force(*c, y.head(75), y.tail(75)) - expected).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(*c->energy(y), 0.0);
}

TEST(ClothGrid, PinnedParticlesHaveZeroInverseMass) {
  const std::vector<std::pair<std::string, std::vector<Eigen::Index>>> modes = {
      {"none", {}}, {"corners", {12, 15}}, {"edge", {12, 13, 14, 15}}};
  for (const auto& [mode, pinned] : modes) {
    auto c = make_cloth({"n=4", "pinned=" + mode});
    EXPECT_EQ(c->pinned(), pinned) << mode;
    for (Eigen::Index p = 0; p < 16; ++p) {
      const bool is_pinned = std::find(pinned.begin(), pinned.end(), p) != pinned.end();
      for (int k = 0; k < 3; ++k)
        EXPECT_EQ(c->inverse_mass()[3 * p + k], is_pinned ? 0.0 : 16.0) << mode << " " << p;
    }
  }
}

TEST(ClothGrid, VelocityDependentExactlyWhenDamped) {
  EXPECT_TRUE(make_cloth({})->velocity_dependent());
  EXPECT_FALSE(make_cloth({"kd=0"})->velocity_dependent());
}

TEST(ClothGrid, MomentumAndEnergyOfAUniformMotion) {
  auto c = make_cloth({"n=3", "mass=2", "g=0"});
  Vec y = c->initial_state();
  for (int p = 0; p < 9; ++p) y.segment<3>(27 + 3 * p) = Vec3(1.0, -2.0, 0.5);
  // Summing 9 particle momenta rounds by at most 9 eps |P|.
  EXPECT_LE((*c->momentum(y) - Vec3(2.0, -4.0, 1.0)).norm(), 9 * kEps * Vec3(2, -4, 1).norm());
  EXPECT_NEAR(*c->energy(y), 0.5 * 2.0 * 5.25, 1e-14);  // M |u|^2 / 2, no stretch
}

// Central differences with step e have error O(e^2 |f'''|) + O(eps |f| / e); at e = 1e-6 s
// both are below 1e-9 of |K| here, so 1e-6 is the tolerance the theory leaves with margin.
// The force is affine in v, so differences in v have no truncation error and take a large
// step (0.01; the velocities are O(1)), which keeps their rounding small as well.
TEST(ClothJacobians, ExactStiffnessAndDampingMatchFiniteDifferences) {
  for (const char* law : {"law=absolute", "law=strain"}) {
    const ContactScene scene(7, {law});
    ASSERT_EQ(scene.penetrating(), 4) << "the scene must exercise the contact terms";
    const Cloth& c = *scene.cloth;
    SpMat K, D;
    ASSERT_TRUE(c.force_jacobians(0.0, scene.x, scene.v, &K, &D, Stiffness::exact));
    const double e = 1e-6 * c.spacing();
    const Eigen::MatrixXd K_fd = finite_difference_jacobian(c, scene.x, scene.v, true, e);
    const Eigen::MatrixXd D_fd = finite_difference_jacobian(c, scene.x, scene.v, false, 0.01);
    EXPECT_LE(max_abs(Eigen::MatrixXd(K) - K_fd), 1e-6 * max_abs(K_fd)) << law;
    EXPECT_LE(max_abs(Eigen::MatrixXd(D) - D_fd), 1e-6 * max_abs(D_fd)) << law;
  }
}

TEST(ClothJacobians, SpringStiffnessIsTheDerivativeOfTheUndampedForce) {
  const ContactScene scene(11, {"kd=0"});
  ASSERT_EQ(scene.penetrating(), 4);
  const Cloth& c = *scene.cloth;
  SpMat K;
  ASSERT_TRUE(c.force_jacobians(0.0, scene.x, scene.v, &K, nullptr, Stiffness::spring));
  const Eigen::MatrixXd K_fd =
      finite_difference_jacobian(c, scene.x, scene.v, true, 1e-6 * c.spacing());
  EXPECT_LE(max_abs(Eigen::MatrixXd(K) - K_fd), 1e-6 * max_abs(K_fd));
  const Eigen::MatrixXd Kd(K);
  EXPECT_EQ(max_abs(Kd - Kd.transpose()), 0.0) << "the notes' K is symmetric";
}

// spring_definite drops exactly the indefinite terms: on a compressed cloth -K (spring) has a
// clearly negative eigenvalue, -K (spring_definite) none; on a stretched cloth they agree.
TEST(ClothJacobians, DefiniteStiffnessDropsOnlyTheIndefiniteTerms) {
  auto c = make_cloth({"n=4", "pinned=none"});
  std::mt19937 rng(3);
  const Vec v = Vec::Zero(c->dofs());
  const Vec compressed = 0.7 * c->rest_positions() + uniform(c->dofs(), 0.05 * c->spacing(), rng);
  SpMat K_spring, K_definite;
  c->force_jacobians(0.0, compressed, v, &K_spring, nullptr, Stiffness::spring);
  c->force_jacobians(0.0, compressed, v, &K_definite, nullptr, Stiffness::spring_definite);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> spring(-Eigen::MatrixXd(K_spring));
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> definite(-Eigen::MatrixXd(K_definite));
  const double scale = definite.eigenvalues().maxCoeff();
  EXPECT_LT(spring.eigenvalues().minCoeff(), -0.01 * scale);
  EXPECT_GE(definite.eigenvalues().minCoeff(), -1e-12 * scale);

  const Vec stretched = 1.2 * c->rest_positions() + uniform(c->dofs(), 0.02 * c->spacing(), rng);
  c->force_jacobians(0.0, stretched, v, &K_spring, nullptr, Stiffness::spring);
  c->force_jacobians(0.0, stretched, v, &K_definite, nullptr, Stiffness::spring_definite);
  EXPECT_EQ(max_abs(Eigen::MatrixXd(K_spring) - Eigen::MatrixXd(K_definite)), 0.0);
}

// f = -grad(potential) for the conservative forces: springs, anchors, gravity and contact.
TEST(ClothEnergy, ForceIsMinusTheGradientOfThePotential) {
  const ContactScene scene(5, {"kd=0", "law=strain"});
  ASSERT_EQ(scene.penetrating(), 4);
  const Cloth& c = *scene.cloth;
  const Eigen::Index n = c.dofs();
  Vec y(2 * n);
  y << scene.x, Vec::Zero(n);
  const Vec f = force(c, scene.x, Vec::Zero(n));
  const double e = 1e-6 * c.spacing();
  Vec gradient(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    Vec yp = y, ym = y;
    yp[k] += e;
    ym[k] -= e;
    gradient[k] = (*c.energy(yp) - *c.energy(ym)) / (2.0 * e);
  }
  EXPECT_LE((f + gradient).cwiseAbs().maxCoeff(), 1e-6 * f.cwiseAbs().maxCoeff());
}

// Every spring's f_j = -f_i: on a free cloth without external forces the forces sum to zero
// up to the rounding of accumulating them. Recursive summation of k terms errs by at most
// (k - 1) eps times the sum of their magnitudes: at most 12 springs meet at a particle and 36
// particle forces are summed, each spring contribution counted at both its ends.
TEST(ClothEnergy, InternalForcesSumToZero) {
  auto c = make_cloth({"n=6", "pinned=none", "g=0", "kd=3"});
  std::mt19937 rng(17);
  const Vec x = deformed(*c, 0.2, rng);
  const Vec v = uniform(c->dofs(), 1.0, rng);
  const Vec f = force(*c, x, v);
  double contributions = 0.0;
  for (const NetworkSpring& s : c->springs())
    contributions += spring_force(s.spring, x.segment<3>(3 * s.i), x.segment<3>(3 * s.j),
                                  v.segment<3>(3 * s.i), v.segment<3>(3 * s.j))
                         .cwiseAbs()
                         .sum();
  Vec3 total = Vec3::Zero();
  for (Eigen::Index p = 0; p < 36; ++p) total += f.segment<3>(3 * p);
  EXPECT_LE(total.cwiseAbs().maxCoeff(), (12 + 36) * kEps * 2.0 * contributions);
  EXPECT_GT(f.cwiseAbs().maxCoeff(), 1.0) << "the deformation must produce real forces";
}

TEST(ClothStiffness, MatrixFreeProductEqualsTheAssembledMatrix) {
  ContactScene scene(23);
  const Cloth& c = *scene.cloth;
  std::mt19937 rng(29);
  const Vec p = uniform(c.dofs(), 1.0, rng);
  for (Stiffness kind : {Stiffness::exact, Stiffness::spring, Stiffness::spring_definite}) {
    SpMat K;
    c.force_jacobians(0.0, scene.x, scene.v, &K, nullptr, kind);
    const Vec assembled = K * p;
    Vec matrix_free(c.dofs());
    c.apply_stiffness(0.0, scene.x, scene.v, kind, p, matrix_free);
    // Both sum the same block products in different orders: rounding only.
    EXPECT_LE((matrix_free - assembled).cwiseAbs().maxCoeff(),
              1e-13 * assembled.cwiseAbs().maxCoeff())
        << static_cast<int>(kind);
  }
}

TEST(ClothStiffness, RefillInPlaceKeepsThePatternAndEqualsAFreshBuild) {
  ContactScene first(31), second(37);
  const Cloth& c = *first.cloth;
  SpMat K, D;
  c.force_jacobians(0.0, first.x, first.v, &K, &D, Stiffness::exact);
  const double* k_values = K.valuePtr();
  const int* k_inner = K.innerIndexPtr();
  const double* d_values = D.valuePtr();
  c.force_jacobians(0.0, second.x, second.v, &K, &D, Stiffness::exact);
  EXPECT_EQ(K.valuePtr(), k_values) << "refilled in place, not rebuilt";
  EXPECT_EQ(K.innerIndexPtr(), k_inner);
  EXPECT_EQ(D.valuePtr(), d_values);

  SpMat K_fresh, D_fresh;
  c.force_jacobians(0.0, second.x, second.v, &K_fresh, &D_fresh, Stiffness::exact);
  EXPECT_EQ(max_abs(Eigen::MatrixXd(K) - Eigen::MatrixXd(K_fresh)), 0.0);
  EXPECT_EQ(max_abs(Eigen::MatrixXd(D) - Eigen::MatrixXd(D_fresh)), 0.0);
  EXPECT_EQ(K.nonZeros(), c.stiffness_pattern().nonZeros());

  // A matrix with another pattern is rebuilt to the cloth's.
  SpMat other(c.dofs(), c.dofs());
  other.setIdentity();
  c.force_jacobians(0.0, second.x, second.v, &other, nullptr, Stiffness::exact);
  EXPECT_EQ(max_abs(Eigen::MatrixXd(other) - Eigen::MatrixXd(K_fresh)), 0.0);
}

TEST(ClothStiffness, EvaluationsAreCounted) {
  auto c = make_cloth({"n=3"});
  const Vec y = c->initial_state();
  const Eigen::Index n = c->dofs();
  c->reset_counters();
  Vec f(n), out(n);
  c->force(0.0, y.head(n), y.tail(n), f);
  SpMat K;
  c->force_jacobians(0.0, y.head(n), y.tail(n), &K, nullptr);
  c->apply_stiffness(0.0, y.head(n), y.tail(n), Stiffness::exact, f, out);
  EXPECT_EQ(c->counters().rhs, 1);
  EXPECT_EQ(c->counters().jacobian, 1);
}

// The header's stability numbers for the default cloth, from the spectrum at rest: symplectic
// Euler (undamped) needs h omega_max < 2; explicit Euler needs |1 + h lambda| <= 1 for every
// eigenvalue lambda of the first-order Jacobian, i.e. h <= -2 Re(lambda) / |lambda|^2.
TEST(ClothStability, DefaultClothNeedsExplicitStepsInTheNotesRange) {
  auto c = make_cloth({});
  const Vec y = c->initial_state();
  const Eigen::Index n = c->dofs();
  SpMat K, D;
  c->force_jacobians(0.0, y.head(n), y.tail(n), &K, &D, Stiffness::spring);
  std::vector<Eigen::Index> free;
  for (Eigen::Index i = 0; i < n; ++i)
    if (c->inverse_mass()[i] > 0.0) free.push_back(i);
  const auto f = static_cast<Eigen::Index>(free.size());
  const Eigen::MatrixXd Kd(K), Dd(D);
  Eigen::MatrixXd MK(f, f), MD(f, f);  // M^-1 K and M^-1 D on the free DOFs
  for (Eigen::Index a = 0; a < f; ++a)
    for (Eigen::Index b = 0; b < f; ++b) {
      MK(a, b) = Kd(free[a], free[b]) / c->particle_mass();
      MD(a, b) = Dd(free[a], free[b]) / c->particle_mass();
    }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> stiff(-MK);
  const double omega_max = std::sqrt(stiff.eigenvalues().maxCoeff());
  EXPECT_NEAR(omega_max, 2.07e3, 0.01 * 2.07e3);
  EXPECT_NEAR(2.0 / omega_max, 9.7e-4, 0.1e-4);

  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(2 * f, 2 * f);
  J.topRightCorner(f, f).setIdentity();
  J.bottomLeftCorner(f, f) = MK;
  J.bottomRightCorner(f, f) = MD;
  Eigen::EigenSolver<Eigen::MatrixXd> spectrum(J, false);
  double h_explicit = std::numeric_limits<double>::infinity();
  for (const auto& lambda : spectrum.eigenvalues())
    if (std::abs(lambda) > 1e-6 * omega_max)
      h_explicit = std::min(h_explicit, -2.0 * lambda.real() / std::norm(lambda));
  EXPECT_NEAR(h_explicit, 1.07e-4, 0.02e-4);
}

TEST(ClothParameters, BadValuesAreRejectedWithTheParameterNamed) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> bad = {
      {{"n=1"}, "n"},
      {{"ks_structural=-1"}, "ks_structural"},
      {{"kd=-0.5"}, "kd"},
      {{"pinned=middle"}, "pinned"},
      {{"law=hooke"}, "law"},
      {{"obstacle=sphere", "sphere_z=-0.2"}, "obstacle"},               // reaches z = 0.1
      {{"obstacle=sphere", "sphere_x=1.2", "sphere_z=0"}, "obstacle"},  // cuts an edge
      {{"obstacle=plane", "plane_offset=0"}, "obstacle"},               // touches the cloth
      {{"obstacle=plane", "plane_nx=1", "plane_nz=0", "plane_offset=0.5"}, "obstacle"},
      {{"obstacle=plane", "plane_nz=0"}, "plane_nx"},
  };
  for (const auto& [sets, name] : bad) {
    try {
      make_problem("cloth", sets);
      ADD_FAILURE() << "accepted " << sets.back();
    } catch (const InvalidParameter& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind("parameter " + name, 0), 0u) << what;
      EXPECT_NE(what.find("accepted"), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  }
  // Clear of the cloth is fine: a sphere just below, a floor below, a wall beside it.
  EXPECT_NO_THROW(make_problem("cloth", {"obstacle=sphere"}));
  EXPECT_NO_THROW(make_problem("cloth", {"obstacle=plane"}));
  EXPECT_NO_THROW(
      make_problem("cloth", {"obstacle=plane", "plane_nx=-1", "plane_nz=0", "plane_offset=-1.5"}));
}

TEST(NetworkConstraints, MaxStretchProjectionLeavesAnUnstretchedClothAlone) {
  auto c = make_cloth({"n=5"});
  std::mt19937 rng(41);
  Vec x = deformed(*c, 0.02, rng);  // strains below 10 %
  for (Eigen::Index p : c->pinned()) x.segment<3>(3 * p) = c->rest_positions().segment<3>(3 * p);
  const Vec before = x;
  const ProjectionSettings settings{4, LinkMode::max_stretch, 0.1};
  EXPECT_EQ(c->constraints()->project(x, settings), 0.0);
  EXPECT_EQ(x, before);
}

TEST(NetworkConstraints, RigidLinkViolationShrinksWithSweepsAndPinsHold) {
  auto c = make_cloth({"n=6", "pinned=edge"});
  std::mt19937 rng(43);
  const Vec start = deformed(*c, 0.2, rng);
  double previous = c->constraints()->violation(start, {0, LinkMode::rigid, 0.1});
  EXPECT_GT(previous, 0.05);
  for (int sweeps : {1, 4, 16, 64}) {
    Vec x = start;
    const double after = c->constraints()->project(x, {sweeps, LinkMode::rigid, 0.1});
    EXPECT_EQ(after, c->constraints()->violation(x, {sweeps, LinkMode::rigid, 0.1}));
    EXPECT_LT(after, previous) << sweeps;
    previous = after;
    for (Eigen::Index p : c->pinned())
      EXPECT_EQ(x.segment<3>(3 * p), c->rest_positions().segment<3>(3 * p));
  }
  EXPECT_LT(previous, 1e-3);
}

TEST(NetworkConstraints, MaxStretchProjectionShortensOnlyOverstretchedLinks) {
  auto c = make_cloth({"n=6", "pinned=corners"});
  const NetworkConstraints& constraints =
      dynamic_cast<const NetworkConstraints&>(*c->constraints());
  // Stretch the cloth 30 % along x only: the x links need shortening, the y links do not.
  Vec x = c->rest_positions();
  for (Eigen::Index p = 0; p < 36; ++p) x[3 * p] *= 1.3;
  for (Eigen::Index p : c->pinned()) x.segment<3>(3 * p) = c->rest_positions().segment<3>(3 * p);
  const ProjectionSettings settings{200, LinkMode::max_stretch, 0.1};
  EXPECT_GT(constraints.violation(x, settings), 0.1);
  EXPECT_LT(constraints.project(x, settings), 1e-3);
  for (const DistanceLink& link : constraints.links()) {
    const double L = (x.segment<3>(3 * link.j) - x.segment<3>(3 * link.i)).norm();
    EXPECT_LE(L, 1.1 * link.rest_length * (1.0 + 1e-3));
  }
}

TEST(NetworkConstraints, ObstacleProjectionPutsParticlesOnTheSurface) {
  ContactScene scene(47);
  ASSERT_EQ(scene.penetrating(), 4);
  Vec x = scene.x;
  scene.cloth->constraints()->project(x, {2, LinkMode::max_stretch, 10.0});
  const Obstacle& o = scene.cloth->obstacle();
  for (Eigen::Index p = 0; p < 16; ++p)
    EXPECT_GE((x.segment<3>(3 * p) - o.center()).norm(), o.radius() * (1.0 - 4.0 * kEps)) << p;
}

}  // namespace
}  // namespace odestudy
