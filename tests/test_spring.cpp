// The spring law of the notes: momentum conservation, force = -grad(potential), and the
// Jacobian blocks against finite differences.
#include <gtest/gtest.h>

#include <random>

#include "odestudy/problems/damped_spring.hpp"
#include "odestudy/problems/registry.hpp"
#include "odestudy/problems/spring.hpp"

namespace odestudy {
namespace {

Vec random_vec(std::mt19937& g, Eigen::Index n, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  Vec v(n);
  for (auto& x : v) x = u(g);
  return v;
}

TEST(SpringLaw, ForceIsMinusGradientOfPotential) {
  std::mt19937 g(7);
  for (SpringLaw law : {SpringLaw::absolute, SpringLaw::strain}) {
    Spring s{12.0, 0.0, 0.8, law};
    const Vec3 xi = random_vec(g, 3, 1.0), xj = random_vec(g, 3, 1.0) + Vec3(2, 0, 0);
    const Vec3 f = spring_force(s, xi, xj, Vec3::Zero(), Vec3::Zero());
    // f_i = -dV/dx_i, central differences, error O(d^2) ~ 1e-10 relative
    for (int a = 0; a < 3; ++a) {
      const double d = 1e-5;
      Vec3 xp = xi, xm = xi;
      xp[a] += d;
      xm[a] -= d;
      const double grad = (spring_potential(s, xp, xj) - spring_potential(s, xm, xj)) / (2 * d);
      EXPECT_NEAR(f[a], -grad, 1e-7 * (1 + f.norm()));
    }
  }
}

TEST(SpringLaw, StrainLawDividesTheStretchByRestLength) {
  Spring a{10.0, 0.0, 2.0, SpringLaw::absolute}, s{10.0, 0.0, 2.0, SpringLaw::strain};
  const Vec3 xi(0, 0, 0), xj(3, 0, 0);
  EXPECT_DOUBLE_EQ(spring_force(a, xi, xj, Vec3::Zero(), Vec3::Zero())[0], 10.0);
  EXPECT_DOUBLE_EQ(spring_force(s, xi, xj, Vec3::Zero(), Vec3::Zero())[0], 5.0);
}

class SpringProblem : public ::testing::TestWithParam<std::vector<std::string>> {};

TEST_P(SpringProblem, ForcesConserveMomentumAndJacobiansMatchFiniteDifferences) {
  auto p = make_problem("damped-spring", GetParam());
  const MechanicalSystem& m = *p->mechanical();
  std::mt19937 g(11);
  const Vec x = p->initial_state().head(6) + random_vec(g, 6, 0.2);
  const Vec v = random_vec(g, 6, 1.0);
  Vec f(6);
  m.force(0.0, x, v, f);
  EXPECT_NEAR((f.head(3) + f.tail(3)).norm(), 0.0, 1e-14 * f.norm());  // f_j = -f_i

  SpMat K, D;
  ASSERT_TRUE(m.force_jacobians(0.0, x, v, &K, &D));
  const Eigen::MatrixXd Kd(K), Dd(D);
  const double d = 1e-6;
  Vec fp(6), fm(6);
  for (int j = 0; j < 6; ++j) {
    Vec xp = x, xm = x, vp = v, vm = v;
    xp[j] += d;
    xm[j] -= d;
    vp[j] += d;
    vm[j] -= d;
    m.force(0.0, xp, v, fp);
    m.force(0.0, xm, v, fm);
    const Vec col_k = (fp - fm) / (2 * d);
    m.force(0.0, x, vp, fp);
    m.force(0.0, x, vm, fm);
    const Vec col_d = (fp - fm) / (2 * d);
    // central differences: truncation O(d^2), round-off O(eps |f| / d) ~ 1e-10 |f|
    EXPECT_LE((Kd.col(j) - col_k).norm(), 1e-6 * (1 + Kd.norm())) << "K column " << j;
    EXPECT_LE((Dd.col(j) - col_d).norm(), 1e-6 * (1 + Dd.norm())) << "D column " << j;
  }
  // The first-order Jacobian J = [[0, I], [M^-1 K, M^-1 D]] against differences of rhs.
  SpMat J;
  ASSERT_TRUE(p->jacobian(0.0, (Vec(12) << x, v).finished(), J));
  const Eigen::MatrixXd Jd(J);
  Vec y(12), yp(12), ym(12), gp(12), gm(12);
  y << x, v;
  for (int j = 0; j < 12; ++j) {
    yp = y;
    ym = y;
    yp[j] += d;
    ym[j] -= d;
    p->rhs(0.0, yp, gp);
    p->rhs(0.0, ym, gm);
    EXPECT_LE((Jd.col(j) - (gp - gm) / (2 * d)).norm(), 1e-6 * (1 + Jd.norm())) << j;
  }
}

INSTANTIATE_TEST_SUITE_P(Laws, SpringProblem,
                         ::testing::Values(std::vector<std::string>{},
                                           std::vector<std::string>{"law=strain"},
                                           std::vector<std::string>{"anchored=true", "kd=2"},
                                           std::vector<std::string>{"kd=0", "m1=3"}));

// The exact 1D solution satisfies the equations of motion (residual of the rhs).
TEST(SpringExact, SatisfiesTheEquationOfMotion) {
  for (const auto& sets : std::vector<std::vector<std::string>>{{"spin=0"},
                                                                {"spin=0", "anchored=true"},
                                                                {"spin=0", "kd=8.9442719"},
                                                                {"spin=0", "kd=20", "stretch=0.3"},
                                                                {"spin=0", "law=strain", "l0=2"}}) {
    auto p = make_problem("damped-spring", sets);
    ASSERT_TRUE(p->exact(0.0).has_value());
    EXPECT_LE((*p->exact(0.0) - p->initial_state()).norm(), 1e-15);
    Vec dydt(12);
    for (double t : {0.3, 1.7, 4.0}) {
      const double d = 1e-5;
      const Vec numeric = (*p->exact(t + d) - *p->exact(t - d)) / (2 * d);
      p->rhs(t, *p->exact(t), dydt);
      EXPECT_LE((numeric - dydt).lpNorm<Eigen::Infinity>(), 1e-7) << sets.back() << " t=" << t;
    }
  }
  EXPECT_FALSE(make_problem("damped-spring")->exact(0.0).has_value());  // spin != 0
}

TEST(SpringEnergy, ConsistentWithTheLaw) {
  auto p = make_problem("damped-spring", {"law=strain", "l0=2", "stretch=1", "spin=0", "ks=6"});
  // kinetic 0, potential ks/(2 l0) stretch^2 = 6 / 4 = 1.5
  EXPECT_DOUBLE_EQ(*p->energy(p->initial_state()), 1.5);
}

}  // namespace
}  // namespace odestudy
