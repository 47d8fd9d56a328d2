// The cloth kernels on two threads give bitwise the results of one thread (the spring colouring
// fixes every particle's summation order), with anchors and contact too.
#include <gtest/gtest.h>

#include <set>

#include "integrators/cloth_linear.hpp"
#include "problems/cloth/cloth.hpp"
#include "problems/cloth/parallel.hpp"

namespace odestudy {
namespace {

// n = 64 has 23938 springs, above the kernels' serial threshold.
struct Scene {
  Cloth cloth;
  Vec x, v, p;
  explicit Scene(const std::string& extra) : cloth(parameters(extra)) {
    const Eigen::Index n = cloth.dofs();
    x = cloth.rest_positions();
    v.resize(n);
    p.resize(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      x[k] += 0.05 * cloth.spacing() * std::sin(1.3 * static_cast<double>(k));
      v[k] = std::cos(0.7 * static_cast<double>(k));
      p[k] = std::sin(0.11 * static_cast<double>(k));
    }
  }
  static Parameters parameters(const std::string& extra) {
    Parameters q(cloth_parameters());
    q.set("n", "64");
    if (!extra.empty()) {
      const auto [name, value] = split_assignment(extra);
      q.set(name, value);
    }
    return q;
  }
};

struct Outputs {
  Vec f, kp, Ap;
  SpMat K, D;
};

Outputs evaluate(const Scene& s, int threads) {
  set_kernel_threads(threads);
  Outputs o;
  o.f.resize(s.cloth.dofs());
  o.kp.resize(s.cloth.dofs());
  o.Ap.resize(s.cloth.dofs());
  s.cloth.force(0.0, s.x, s.v, o.f);
  s.cloth.force_jacobians(0.0, s.x, s.v, &o.K, &o.D, Stiffness::exact);
  s.cloth.apply_stiffness(0.0, s.x, s.v, Stiffness::spring_definite, s.p, o.kp);
  symmetric_product(o.D, s.p, o.Ap);
  set_kernel_threads(1);
  return o;
}

bool identical(const Vec& a, const Vec& b) {
  return a.size() == b.size() && std::equal(a.data(), a.data() + a.size(), b.data());
}

TEST(ClothParallel, TwoThreadsGiveBitwiseTheSerialResults) {
  for (const std::string extra : {"", "anchor_ks=10", "obstacle=sphere"}) {
    SCOPED_TRACE(extra);
    const Scene s(extra);
    const Outputs serial = evaluate(s, 1);
    const Outputs parallel = evaluate(s, 2);
    EXPECT_TRUE(identical(serial.f, parallel.f));
    EXPECT_TRUE(identical(serial.kp, parallel.kp));
    EXPECT_TRUE(identical(serial.Ap, parallel.Ap));
    EXPECT_TRUE(identical(Eigen::Map<const Vec>(serial.K.valuePtr(), serial.K.nonZeros()),
                          Eigen::Map<const Vec>(parallel.K.valuePtr(), parallel.K.nonZeros())));
    EXPECT_TRUE(identical(Eigen::Map<const Vec>(serial.D.valuePtr(), serial.D.nonZeros()),
                          Eigen::Map<const Vec>(parallel.D.valuePtr(), parallel.D.nonZeros())));
  }
}

TEST(ClothParallel, ThreadCountIsOptInAndClamped) {
  EXPECT_EQ(kernel_threads(), 1);
  set_kernel_threads(0);
  EXPECT_EQ(kernel_threads(), 1);
  set_kernel_threads(1);
}

}  // namespace
}  // namespace odestudy
