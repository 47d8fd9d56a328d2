// The spring-network kernels, on the cloth, on two threads give bitwise the results of one
// thread (every particle sums its springs in increasing spring order), with anchors and
// contact too; so do they while each kernel's timed choice of the thread count switches; and
// that choice follows its timings (injected, so that nothing here depends on the machine).
#include <gtest/gtest.h>

#include <set>
#include <vector>

#include "odestudy/integrators/linearized_implicit.hpp"
#include "odestudy/problems/cloth/cloth.hpp"
#include "odestudy/problems/network/parallel.hpp"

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

constexpr long kFirst = ThreadChoice::kFirstInterval;
constexpr long kWindow = ThreadChoice::kWindow;

// A clock that advances by the cost the test gives the current thread count, counting the
// calls on each count: with_chosen_threads reads it before and after every call.
struct FakeClock {
  static inline double now = 0.0;
  static inline double cost[3] = {0.0, 1.0, 1.0};
  static inline long reads[3] = {0, 0, 0};
  static double read() {
    const int t = kernel_threads();
    ++reads[t];
    now += cost[t];
    return now;
  }
};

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

// CG's fused vector passes sum fixed blocks in a fixed order: a solve long enough to run them
// in parallel (n above their serial threshold) gives bitwise the serial iterate, and solves.
TEST(ClothParallel, ConjugateGradientsOnTwoThreadsGiveBitwiseTheSerialSolve) {
  const Eigen::Index n = 100'000;
  std::vector<Eigen::Triplet<double>> entries;
  for (Eigen::Index i = 0; i < n; ++i) {
    entries.emplace_back(i, i,
                         4.0 + std::sin(0.3 * static_cast<double>(i)));  // SPD: diagonally dominant
    if (i + 1 < n) {
      entries.emplace_back(i, i + 1, -1.0);
      entries.emplace_back(i + 1, i, -1.0);
    }
  }
  SpMat A(n, n);
  A.setFromTriplets(entries.begin(), entries.end());
  Vec b(n);
  for (Eigen::Index i = 0; i < n; ++i) b[i] = std::cos(0.01 * static_cast<double>(i));
  const Vec inverse_diagonal = A.diagonal().cwiseInverse();
  auto solve = [&](int threads, Vec& x) {
    set_kernel_threads(threads);
    CgWorkspace w;
    w.resize(n);
    x.resize(n);
    const CgResult r = preconditioned_cg([&](CRef q, VRef out) { symmetric_product(A, q, out); },
                                         inverse_diagonal, b, x, 1e-10, 1000, w);
    set_kernel_threads(1);
    return r;
  };
  Vec serial, parallel;
  const CgResult one = solve(1, serial);
  const CgResult two = solve(2, parallel);
  ASSERT_EQ(one.outcome, CgResult::Outcome::converged);
  EXPECT_EQ(one.iterations, two.iterations);
  EXPECT_TRUE(identical(serial, parallel));
  // Solves in one workspace while its choice of the iterations' thread count is forced to one
  // thread and back, through the injected clock.
  set_kernel_clock(FakeClock::read);
  set_kernel_threads(2);
  CgWorkspace w;
  w.resize(n);
  FakeClock::reads[1] = FakeClock::reads[2] = 0;
  for (const double one_thread_cost : {0.5, 2.0, 0.5}) {
    FakeClock::cost[1] = one_thread_cost;
    for (int k = 0; k < 4; ++k) {
      Vec x(n);
      const CgResult r = preconditioned_cg([&](CRef q, VRef out) { symmetric_product(A, q, out); },
                                           inverse_diagonal, b, x, 1e-10, 1000, w);
      EXPECT_EQ(r.iterations, one.iterations);
      EXPECT_TRUE(identical(serial, x));
    }
    EXPECT_EQ(w.threads.narrow(), one_thread_cost < 1.0);
  }
  set_kernel_threads(1);
  set_kernel_clock(nullptr);

  // The recursive residual's bound holds for the true one too, up to round-off growth.
  EXPECT_LT((b - A * serial).norm(), 1e-9 * b.norm());
}

// Feeds `choice` the calls it asks for, each taking seconds(threads); returns the thread counts.
template <class Seconds>
std::vector<int> feed(ThreadChoice& choice, long calls, const Seconds& seconds) {
  std::vector<int> counts;
  for (long c = 0; c < calls; ++c) {
    counts.push_back(choice.next(2));
    choice.record(seconds(counts.back()));
  }
  return counts;
}

std::vector<int> repeated(int count, long times) {
  return std::vector<int>(static_cast<std::size_t>(times), count);
}

std::vector<int> joined(std::vector<int> a, const std::vector<int>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

TEST(ThreadChoice, KeepsTheFasterCountAndProbesTheOtherAtDoublingIntervals) {
  ThreadChoice choice;
  const auto two_faster = [](int threads) { return threads == 2 ? 1.0 : 1.5; };
  // kFirst calls on 2 threads, kWindow on 1, then 2 kFirst on 2 and kWindow on 1.
  EXPECT_EQ(feed(choice, kFirst + kWindow + 2 * kFirst + kWindow, two_faster),
            joined(joined(repeated(2, kFirst), repeated(1, kWindow)),
                   joined(repeated(2, 2 * kFirst), repeated(1, kWindow))));
  EXPECT_FALSE(choice.narrow());
  EXPECT_EQ(choice.interval(), 4 * kFirst);
  for (int probe = 0; probe < 20; ++probe) feed(choice, choice.interval() + kWindow, two_faster);
  EXPECT_EQ(choice.interval(), ThreadChoice::kLongestInterval);
}

TEST(ThreadChoice, FallsBackToOneThreadWhenItIsFasterAndReturnsWhenTwoAreAgain) {
  ThreadChoice choice;
  feed(choice, 3 * kFirst, [](int) { return 1.0; });  // a tie keeps 2 threads
  ASSERT_FALSE(choice.narrow());
  const auto one_faster = [](int threads) { return threads == 1 ? 1.0 : 4.0; };
  // 2 kFirst - kWindow calls into the doubled interval: its last kWindow and the probe's
  // kWindow switch, and the interval starts again.
  feed(choice, 2 * kWindow, one_faster);
  EXPECT_TRUE(choice.narrow());
  EXPECT_EQ(choice.interval(), kFirst);
  // Now on 1 thread, probing 2.
  EXPECT_EQ(feed(choice, kFirst + kWindow, one_faster),
            joined(repeated(1, kFirst), repeated(2, kWindow)));
  EXPECT_TRUE(choice.narrow());
  const auto two_faster = [](int threads) { return threads == 2 ? 1.0 : 1.5; };
  EXPECT_EQ(feed(choice, 2 * kFirst + kWindow, two_faster),
            joined(repeated(1, 2 * kFirst), repeated(2, kWindow)));
  EXPECT_FALSE(choice.narrow());
  EXPECT_EQ(choice.interval(), kFirst);
}

// The probe compares the total of its kWindow calls with the last kWindow calls before it:
// one slow call (a descheduled thread) counts fully.
TEST(ThreadChoice, ComparesTotalsOfTheWindows) {
  ThreadChoice choice;
  long call = 0;
  feed(choice, kFirst + kWindow, [&](int threads) {
    ++call;
    if (threads == 1) return 1.2;
    return call == kFirst ? 1.0 + kWindow : 1.0;  // one stalled call among the last kWindow
  });
  EXPECT_TRUE(choice.narrow());
}

// Every call of each kernel, on 2 threads, while its choice is forced to one thread and back
// (by the injected clock), gives bitwise the serial result.
TEST(ClothParallel, KernelsGiveBitwiseTheSerialResultsAcrossTheTimedSwitch) {
  const Scene s("anchor_ks=10");
  const Outputs serial = evaluate(s, 1);
  set_kernel_clock(FakeClock::read);
  set_kernel_threads(2);
  FakeClock::reads[1] = FakeClock::reads[2] = 0;
  Outputs o;
  o.f.resize(s.cloth.dofs());
  o.kp.resize(s.cloth.dofs());
  int mismatches = 0;
  long two_threads_before_phase = 0;
  for (int phase = 0; phase < 2; ++phase) {
    FakeClock::cost[1] = phase == 0 ? 0.5 : 2.0;  // one thread faster, then slower
    two_threads_before_phase = FakeClock::reads[2];
    for (long call = 0; call < 3 * (kFirst + kWindow); ++call) {
      s.cloth.force(0.0, s.x, s.v, o.f);
      s.cloth.force_jacobians(0.0, s.x, s.v, &o.K, &o.D, Stiffness::exact);
      s.cloth.apply_stiffness(0.0, s.x, s.v, Stiffness::spring_definite, s.p, o.kp);
      mismatches += !identical(serial.f, o.f) + !identical(serial.kp, o.kp) +
                    !identical(Eigen::Map<const Vec>(serial.K.valuePtr(), serial.K.nonZeros()),
                               Eigen::Map<const Vec>(o.K.valuePtr(), o.K.nonZeros())) +
                    !identical(Eigen::Map<const Vec>(serial.D.valuePtr(), serial.D.nonZeros()),
                               Eigen::Map<const Vec>(o.D.valuePtr(), o.D.nonZeros()));
    }
  }
  set_kernel_threads(1);
  set_kernel_clock(nullptr);
  EXPECT_EQ(mismatches, 0);
  // Each of the 3 kernels reads the clock twice a call. The switch to one thread happened, and
  // the one back: the last phase ran more calls on 2 threads than its probes of kWindow calls.
  EXPECT_GT(FakeClock::reads[1], 3 * 2 * kFirst);
  EXPECT_GT(FakeClock::reads[2] - two_threads_before_phase, 3 * 2 * kWindow);
}

TEST(ClothParallel, ThreadCountIsOptInAndClamped) {
  EXPECT_EQ(kernel_threads(), 1);
  set_kernel_threads(0);
  EXPECT_EQ(kernel_threads(), 1);
  set_kernel_threads(1);
}

}  // namespace
}  // namespace odestudy
