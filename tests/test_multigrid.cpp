// The geometric multigrid of solver=mg (integrators/multigrid.hpp) on a cloth and a soft body:
// the prolongations reproduce constants and linear functions of the rest coordinates, the
// V-cycle is a symmetric positive definite operator and the textbook V-cycle's map (also on
// one unknown a node), mg's step is the direct solve's within the CG tolerance's bound, its CG
// iterations stay bounded as the cloth is refined, and the memory estimate bounds the
// hierarchy (the fallback at the CG's cap: test_linear_solvers.cpp).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseLU>
#include <iostream>
#include <random>

#include "linearized_runs.hpp"
#include "odestudy/integrators/linearized_implicit.hpp"
#include "odestudy/integrators/multigrid.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// Baraff-Witkin's A dv = b at state y (h = 1/60), as the integrator builds it.
struct System {
  ImplicitSystemMatrix A;
  Vec x, v, b, free;
  double min_mass = 0.0;  // A >= M on the free DOFs: its smallest eigenvalue is at least this
};

System system_at(const Problem& p, const Vec& y) {
  const MechanicalSystem& m = *p.mechanical();
  const Eigen::Index n = m.dofs();
  System s;
  s.x.resize(n);
  s.v.resize(n);
  m.split(y, s.x, s.v);
  Vec f(n);
  m.force(0.0, s.x, s.v, f);
  SpMat K, D;
  m.force_jacobians(0.0, s.x, s.v, &K, &D, Stiffness::spring_definite);
  K.makeCompressed();
  D.makeCompressed();
  s.A.build(K, &D, m.inverse_mass());
  s.A.fill(kFrame, K, &D);
  const Vec& w = m.inverse_mass();
  s.free = (w.array() > 0.0).cast<double>().matrix();
  s.b = kFrame * s.free.cwiseProduct(f + kFrame * (K * s.v));
  s.min_mass = 1.0;  // the fixed DOFs' identity rows
  for (Eigen::Index i = 0; i < n; ++i)
    if (w[i] > 0.0) s.min_mass = std::min(s.min_mass, 1.0 / w[i]);
  return s;
}

struct Case {
  std::string name;
  std::unique_ptr<Problem> p;
};

// A cloth of 3 * 24^2 unknowns and the default soft body refined to a few thousand: both above
// the coarsest level's size, so that the hierarchy has coarse levels.
std::vector<Case> cases() {
  std::vector<Case> c;
  c.push_back({"cloth n=24", make_problem("cloth", {"n=24"})});
  c.push_back({"softbody spacing=0.12", make_problem("softbody", {"spacing=0.12"})});
  return c;
}

TEST(Multigrid, ProlongationsReproduceConstantsAndLinearFunctions) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const Vec y = c.p->initial_state();
    const System s = system_at(*c.p, y);
    GeometricMultigrid mg;
    mg.build(s.x, s.A.matrix(), s.free);
    ASSERT_GE(mg.levels(), 2) << "fine DOFs " << mg.dofs(0);
    const double extent = (s.x.maxCoeff() - s.x.minCoeff());
    for (int l = 0; l + 1 < mg.levels(); ++l) {
      const SpMat P = mg.prolongation(l);
      const Vec& fine_x = mg.positions(l);
      const Vec& coarse_x = mg.positions(l + 1);
      const Vec free = l == 0 ? s.free : Vec::Ones(mg.dofs(l));
      // f(X) = a . X + 1 in each component (a different a per component), and the constant 1.
      const Eigen::Matrix3d a{{0.3, -1.1, 0.7}, {2.0, 0.5, -0.4}, {-0.2, 0.9, 1.3}};
      auto linear = [&](const Vec& x, bool constant) {
        Vec out(x.size());
        for (Eigen::Index node = 0; node < x.size() / 3; ++node)
          for (int k = 0; k < 3; ++k)
            out[3 * node + k] = 1.0 + (constant ? 0.0 : a.row(k).dot(x.segment<3>(3 * node)));
        return out;
      };
      for (const bool constant : {true, false}) {
        const Vec fine = P * linear(coarse_x, constant);
        const Vec expected = free.cwiseProduct(linear(fine_x, constant));
        // Round-off of a sum of at most 8 weighted terms of size up to |a| extent + 1 (the
        // positions within 1e-9 of a lattice spacing snapped to it add 1e-9 of one).
        const double scale = 1.0 + a.norm() * extent;
        const double bound = 64.0 * kEps * scale + (constant ? 0.0 : 1e-9 * a.norm() * extent);
        EXPECT_LE((fine - expected).lpNorm<Eigen::Infinity>(), bound)
            << "level " << l << (constant ? " constants" : " linear");
      }
    }
  }
}

// u.Bv = v.Bu and u.Bu > 0 for random u, v on the free DOFs (B is zero on the fixed ones).
void expect_symmetric_positive_definite(GeometricMultigrid& mg, CRef free) {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  const Eigen::Index n = mg.dofs(0);
  auto random = [&](Vec& u) {
    for (Eigen::Index i = 0; i < n; ++i) u[i] = free[i] * normal(rng);
  };
  Vec u(n), v(n), Bu(n), Bv(n);
  for (int trial = 0; trial < 10; ++trial) {
    random(u);
    random(v);
    mg.apply(u, Bu);
    mg.apply(v, Bv);
    // B is symmetric in exact arithmetic; computed, u.Bv and v.Bu differ by round-off, each
    // entry of B v a result of some thousand operations (the sweeps, the restrictions and
    // the coarse solve): bounded by 1e4 eps |u| |Bv|.
    const double asymmetry = std::abs(u.dot(Bv) - v.dot(Bu));
    EXPECT_LE(asymmetry, 1e4 * kEps * (u.norm() * Bv.norm() + v.norm() * Bu.norm()));
    EXPECT_GT(u.dot(Bu), 0.0);
    EXPECT_GT(v.dot(Bv), 0.0);
  }
}

// The V-cycle as the textbook writes it, from mg's public operators (P_l, A_l): block
// Gauss-Seidel as sparse LU solves with each level's block lower (forward sweep) and block
// upper (backward sweep) triangles, residuals as b - A z, the coarsest level by a sparse
// Cholesky. mg computes the same linear map with fused, reordered passes.
Vec reference_cycle(const GeometricMultigrid& mg, const SpMat& fine, int level, const Vec& b) {
  const SpMat& A = level == 0 ? fine : mg.coarse_matrix(level - 1);
  if (level + 1 == mg.levels()) return Eigen::SimplicialLLT<SpMat>(A).solve(b);
  const Eigen::Index bs = A.rows() % 3 == 0 ? 3 : 1;
  SpMat lower = A, upper = A;
  lower.prune([bs](Eigen::Index i, Eigen::Index j, double) { return j / bs <= i / bs; });
  upper.prune([bs](Eigen::Index i, Eigen::Index j, double) { return j / bs >= i / bs; });
  lower.makeCompressed();
  upper.makeCompressed();
  Eigen::SparseLU<SpMat> forward(lower), backward(upper);
  Vec z = forward.solve(b);
  const SpMat P = mg.prolongation(level);
  const Vec coarse = P.transpose() * (b - A * z);
  z += P * reference_cycle(mg, fine, level + 1, coarse);
  z += backward.solve(b - A * z);
  return z;
}

// mg.apply against reference_cycle on random vectors on the free DOFs.
void expect_reference_cycle(GeometricMultigrid& mg, const SpMat& A, CRef free) {
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  Vec u(mg.dofs(0)), Bu(mg.dofs(0));
  for (int trial = 0; trial < 3; ++trial) {
    for (Eigen::Index i = 0; i < u.size(); ++i) u[i] = free[i] * normal(rng);
    mg.apply(u, Bu);
    const Vec expected = reference_cycle(mg, A, 0, u);
    // Two evaluations of one linear map, each entry a result of some thousand operations in
    // either (measured: relative differences of 4e-16 to 6e-15).
    EXPECT_LE((Bu - expected).norm(), 1e4 * kEps * expected.norm());
  }
}

TEST(Multigrid, VCycleIsSymmetricPositiveDefiniteAndTheTextbookCycle) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    Vec y = c.p->initial_state();
    fall(*c.p, {"solver=cholmod"}, 10, y);  // stretched and moving: A far from M
    const System s = system_at(*c.p, y);
    GeometricMultigrid mg;
    mg.build(s.x, s.A.matrix(), s.free);
    ASSERT_GE(mg.levels(), 2);
    ASSERT_TRUE(mg.setup(s.A.matrix()));
    expect_symmetric_positive_definite(mg, s.free);
    expect_reference_cycle(mg, s.A.matrix(), s.free);
  }
}

// The sweeps' path for unknowns that are not particle triples (one DOF a node, rows swept one
// by one): a chain of 3001 unit masses and springs of stiffness 1e3 with its first node fixed,
// A = I + 1e3 L on the free nodes (L the chain's Laplacian), identity row for the fixed one.
TEST(Multigrid, VCycleOnScalarUnknowns) {
  const Eigen::Index n = 3001;
  std::vector<Eigen::Triplet<double>> entries;
  Vec free = Vec::Ones(n), x(n);
  free[0] = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    x[i] = static_cast<double>(i);
    if (free[i] == 0.0) {
      entries.emplace_back(i, i, 1.0);
      continue;
    }
    const double springs = i + 1 < n ? 2.0 : 1.0;
    entries.emplace_back(i, i, 1.0 + 1e3 * springs);
    if (i > 1) entries.emplace_back(i, i - 1, -1e3);
    if (i + 1 < n) entries.emplace_back(i, i + 1, -1e3);
  }
  SpMat A(n, n);
  A.setFromTriplets(entries.begin(), entries.end());
  A.makeCompressed();
  GeometricMultigrid mg;
  mg.build(x, A, free);
  ASSERT_GE(mg.levels(), 2);
  ASSERT_TRUE(mg.setup(A));
  expect_symmetric_positive_definite(mg, free);
  expect_reference_cycle(mg, A, free);
}

// From a fallen state, one step of mg and one of cholmod: the CG stops at |r| <= tol |b|, so
// |dv - dv*| <= tol |b| / lambda_min(A), and lambda_min(A) >= the smallest mass (A = M - h D -
// h^2 K with -D, -K positive semi-definite); the direct solve's own error is cond(A) n eps |dv|,
// cond(A) <= |A|_1 / lambda_min.
TEST(Multigrid, StepIsTheDirectSolveWithinTheCgBound) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    Vec y0 = c.p->initial_state();
    fall(*c.p, {"solver=cholmod"}, 10, y0);
    const System s = system_at(*c.p, y0);
    const double tol = 1e-8;
    Vec direct = y0, iterative = y0;
    auto chol = method("baraff-witkin", {"solver=cholmod"});
    auto mg = method("baraff-witkin", {"solver=mg", fmt::format("cg_tol={}", tol)});
    chol->init(*c.p, 0.0, direct);
    mg->init(*c.p, 0.0, iterative);
    StepStats a, b;
    ASSERT_EQ(chol->step(*c.p, 0.0, kFrame, direct, a), StepStatus::ok) << a.message;
    ASSERT_EQ(mg->step(*c.p, 0.0, kFrame, iterative, b), StepStatus::ok) << b.message;
    EXPECT_GT(b.linear_iterations, 0);
    EXPECT_EQ(b.solver_fallbacks, 0);
    const SpMat& A = s.A.matrix();
    double norm1 = 0.0;
    for (Eigen::Index col = 0; col < A.cols(); ++col)
      norm1 = std::max(norm1, A.col(col).cwiseAbs().sum());
    const Eigen::Index n = A.rows();
    const Vec dv = direct.tail(n) - y0.tail(n);
    const double bound = tol * s.b.norm() / s.min_mass +
                         norm1 / s.min_mass * static_cast<double>(n) * kEps * dv.norm();
    // y = [x; v]: the error in v is that in dv, in x h times it.
    EXPECT_LE((iterative - direct).norm(), (1.0 + kFrame) * bound);
  }
}

// Multigrid promises convergence independent of the mesh size: the CG iterations a step of
// the fall at h = 1/60 stay bounded as the cloth is refined.
TEST(Multigrid, IterationsStayBoundedAsTheClothIsRefined) {
  std::vector<double> per_step;
  const long steps = 20;
  for (const int n : {24, 48, 96}) {
    auto p = make_problem("cloth", {fmt::format("n={}", n)});
    Vec y = p->initial_state();
    const StepStats stats = fall(*p, {"solver=mg"}, steps, y);
    EXPECT_EQ(stats.solver_fallbacks, 0);
    per_step.push_back(static_cast<double>(stats.linear_iterations) / steps);
    std::cout << "n = " << n << ": " << per_step.back() << " CG iterations a step\n";
  }
  EXPECT_LE(per_step.back(), 2.0 * per_step.front());
}

// linearized_implicit_bytes' share for mg (the estimate with solver=mg less that with the
// jacobi CG, which stores nothing of its own) bounds the hierarchy's measured bytes, by less
// than a factor 2, on cloths and a soft body.
TEST(Multigrid, MemoryEstimateBoundsTheHierarchy) {
  std::vector<Case> all = cases();
  all.push_back({"cloth n=64", make_problem("cloth", {"n=64"})});
  all.push_back({"softbody spacing=0.08", make_problem("softbody", {"spacing=0.08"})});
  for (const Case& c : all) {
    SCOPED_TRACE(c.name);
    const System s = system_at(*c.p, c.p->initial_state());
    GeometricMultigrid mg;
    mg.build(s.x, s.A.matrix(), s.free);
    // The network's size from its K (a 3x3 block per particle and two per spring), as the
    // problem's registry entry gives it from the parameters.
    NetworkSize size;
    size.particles = static_cast<double>(s.A.matrix().rows()) / 3.0;
    size.springs = (static_cast<double>(s.A.matrix().nonZeros()) / 9.0 - size.particles) / 2.0;
    LinearSolveOptions options;
    options.solver = LinearSolver::mg;
    const double with_mg = linearized_implicit_bytes(size, options);
    options.solver = LinearSolver::jacobi;
    const double estimate = with_mg - linearized_implicit_bytes(size, options);
    std::cout << c.name << ": particles " << size.particles << ", K entries "
              << size.jacobian_entries() << ", A entries " << s.A.matrix().nonZeros() << ", levels "
              << mg.levels() << ", hierarchy " << mg.bytes() << " B, estimate " << estimate
              << " B\n";
    EXPECT_GE(estimate, mg.bytes());
    EXPECT_LT(estimate, 2.0 * mg.bytes());
  }
}

}  // namespace
}  // namespace odestudy
