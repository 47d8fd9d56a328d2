// The Newton methods' velocity-block solve (integrators/stage_newton.hpp) against the full
// 2n system: the same Newton iterates, hence the same steps and the same iteration counts.
//
// Bound: both runs stop when an update |dz|_inf <= tol (1 + |z|_inf), and Newton converges
// quadratically, so each run's converged stage value lies within about tol (1 + |z|_inf) of
// the stage equation's root; the two differ by at most 2 tol (1 + |z|_inf) a step, added up
// over the steps (the implicit step does not amplify differences on these damped systems).
// The iterates themselves differ by round-off only, so the counts agree exactly.
#include <gtest/gtest.h>

#include "newton_runs.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

NewtonRun run_steps(const Problem& p, const std::string& method, const std::string& system,
                    double h, long steps, double tol) {
  Parameters options(find_integrator(method)->options);
  options.set("newton_system", system);
  options.set_value("newton_tol", tol);
  return run_newton_steps(p, method, options, h, steps);
}

void expect_same_steps(const Problem& p, double h, long steps) {
  const double tol = 1e-10;
  for (const std::string method : {"implicit-euler", "implicit-midpoint"}) {
    const NewtonRun block = run_steps(p, method, "auto", h, steps, tol);
    const NewtonRun full = run_steps(p, method, "full", h, steps, tol);
    ASSERT_EQ(block.states.size(), static_cast<std::size_t>(steps)) << method;
    ASSERT_EQ(full.states.size(), static_cast<std::size_t>(steps)) << method;
    EXPECT_EQ(block.iterations, full.iterations) << method;
    EXPECT_EQ(block.linear_solves, full.linear_solves) << method;
    double bound = 0.0;
    for (long k = 0; k < steps; ++k) {
      const Vec& z = full.states[static_cast<std::size_t>(k)];
      bound += 2.0 * tol * (1.0 + z.lpNorm<Eigen::Infinity>());
      EXPECT_LE((block.states[static_cast<std::size_t>(k)] - z).lpNorm<Eigen::Infinity>(), bound)
          << method << " step " << k;
    }
    // The steps did something: the state moved by far more than the bound.
    EXPECT_GT((full.states.back() - p.initial_state()).lpNorm<Eigen::Infinity>(), 1e3 * bound)
        << method;
  }
}

// n = 6 (108 DOFs: the sparse LU of the block), dampers on, two corners pinned, at the frame
// step h = 1/60.
TEST(NewtonVelocityBlock, SameStepsAsTheFullSystemOnDampedPinnedCloth) {
  auto cloth = make_problem("cloth", {"n=6", "kd=2", "pinned=corners"});
  const Vec& w = cloth->mechanical()->inverse_mass();
  ASSERT_GT((w.array() == 0.0).count(), 0);  // pinned DOFs take part
  expect_same_steps(*cloth, 1.0 / 60.0, 10);
}

// The damped spring: a few DOFs (the dense LU of the block).
TEST(NewtonVelocityBlock, SameStepsAsTheFullSystemOnDampedSpring) {
  auto spring = make_problem("damped-spring");
  ASSERT_TRUE(spring->mechanical()->velocity_dependent());
  ASSERT_TRUE(spring->mechanical()->has_force_jacobians());  // the velocity block applies
  expect_same_steps(*spring, 0.05, 20);
}

// Pinned DOFs stay where they are, at rest, through the velocity block.
TEST(NewtonVelocityBlock, PinnedDofsStayFixed) {
  auto cloth = make_problem("cloth", {"n=6", "kd=2", "pinned=corners"});
  const MechanicalSystem& m = *cloth->mechanical();
  const Vec y0 = cloth->initial_state();
  const NewtonRun r = run_steps(*cloth, "implicit-euler", "auto", 1.0 / 60.0, 10, 1e-10);
  ASSERT_EQ(r.states.size(), 10U);
  const Eigen::Index n = m.dofs();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (m.inverse_mass()[i] != 0.0) continue;
    EXPECT_EQ(r.states.back()[i], y0[i]) << "x of DOF " << i;
    EXPECT_EQ(r.states.back()[n + i], 0.0) << "v of DOF " << i;
  }
}

}  // namespace
}  // namespace odestudy
