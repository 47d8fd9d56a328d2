// Jacobians are refilled in place: a long implicit run evaluates them once per Newton
// iteration, so their storage must not grow from call to call (it once did, by one entry per
// nonzero and call, and made the run's cost quadratic in its number of steps).
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

// Every problem with an analytic Jacobian: after the first evaluation, 1000 more keep the
// same allocation and the same values, and the values are the rhs's derivative.
TEST(JacobianStorage, RefillKeepsTheAllocationOfEveryProblem) {
  for (const auto& entry : problem_registry()) {
    auto p = make_problem(entry.name, entry.name == "cloth" ? std::vector<std::string>{"n=3"}
                                                            : std::vector<std::string>{});
    if (!p->has_jacobian()) continue;
    SCOPED_TRACE(entry.name);
    const Vec y = p->initial_state();
    SpMat J;
    ASSERT_TRUE(p->jacobian(0.0, y, J));
    const Eigen::MatrixXd first = Eigen::MatrixXd(J);
    const auto allocated = J.data().allocatedSize();
    for (int k = 0; k < 1000; ++k) ASSERT_TRUE(p->jacobian(0.0, y, J));
    EXPECT_EQ(J.data().allocatedSize(), allocated);
    EXPECT_EQ(Eigen::MatrixXd(J), first);

    // Central differences of the rhs: exact for the linear problems, O(d^2) otherwise.
    const Eigen::Index n = y.size();
    Vec fp(n), fm(n);
    for (Eigen::Index j = 0; j < n; ++j) {
      const double d = 1e-6 * std::max(1.0, std::abs(y[j]));
      Vec yp = y, ym = y;
      yp[j] += d;
      ym[j] -= d;
      p->rhs(0.0, yp, fp);
      p->rhs(0.0, ym, fm);
      const Vec column = (fp - fm) / (2.0 * d);
      EXPECT_LE((column - first.col(j)).lpNorm<Eigen::Infinity>(),
                1e-6 * std::max(1.0, first.col(j).lpNorm<Eigen::Infinity>()))
          << "column " << j;
    }
  }
}

}  // namespace
}  // namespace odestudy
