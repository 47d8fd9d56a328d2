// The spring-network kernels, on the cloth, on two threads give bitwise the results of one
// thread (every particle sums its springs in increasing spring order), with anchors and
// contact too; so do they while each kernel's timed choice of the thread count switches; and
// that choice follows its timings (injected, so that nothing here depends on the machine).
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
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
  explicit Scene(const std::string& extra, int size = 64) : cloth(parameters(extra, size)) {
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
  static Parameters parameters(const std::string& extra, int n) {
    Parameters q(cloth_parameters());
    q.set("n", std::to_string(n));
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
constexpr long kLongest = ThreadChoice::kLongestInterval;
constexpr long kWindow = ThreadChoice::kWindow;
// The most calls a choice fed calls of at least kWindowSeconds each takes to switch: the
// longest stay after a comparison of 2 kWindow calls, and the next comparison.
constexpr long kMostCallsToSwitch = (kLongest + 1) * 2 * kWindow;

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
  ASSERT_EQ(one.outcome, CgResult::Outcome::converged);
  // Solves, each in a new workspace, while the iterations' shared choice of the thread count
  // (one for every CG of n unknowns) is forced to one thread and back through the injected
  // clock; before any solve on two threads with the real clock, so that the choice starts
  // fresh.
  set_kernel_clock(FakeClock::read);
  set_kernel_threads(2);
  SharedThreadChoice& choice = shared_thread_choice(TimedKernel::cg_iteration, n, 2);
  for (const double one_thread_cost : {0.5, 2.0, 0.5}) {
    FakeClock::cost[1] = one_thread_cost;
    const bool narrow = one_thread_cost < 1.0;
    long calls = 0;
    while (choice.state().narrow() != narrow && calls < kMostCallsToSwitch) {
      CgWorkspace w;
      w.resize(n);
      Vec x(n);
      const CgResult r = preconditioned_cg([&](CRef q, VRef out) { symmetric_product(A, q, out); },
                                           inverse_diagonal, b, x, 1e-10, 1000, w);
      EXPECT_EQ(r.iterations, one.iterations);
      EXPECT_TRUE(identical(serial, x));
      calls += r.iterations;
    }
    EXPECT_EQ(choice.state().narrow(), narrow);
  }
  set_kernel_threads(1);
  set_kernel_clock(nullptr);
  const CgResult two = solve(2, parallel);
  EXPECT_EQ(one.iterations, two.iterations);
  EXPECT_TRUE(identical(serial, parallel));

  // The recursive residual's bound holds for the true one too, up to round-off growth.
  EXPECT_LT((b - A * serial).norm(), 1e-9 * b.norm());
}

// Feeds `choice` the calls it asks for, each taking seconds(threads); returns the thread counts.
template <class Seconds>
std::vector<int> feed(ThreadChoice& choice, long calls, const Seconds& seconds) {
  std::vector<int> counts;
  for (long c = 0; c < calls; ++c) {
    counts.push_back(choice.next(2));
    choice.record(counts.back(), seconds(counts.back()));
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

// `pairs` times first, second.
std::vector<int> alternating(int first, int second, long pairs) {
  std::vector<int> counts;
  for (long k = 0; k < pairs; ++k) {
    counts.push_back(first);
    counts.push_back(second);
  }
  return counts;
}

TEST(ThreadChoice, StartsByAlternatingThenStaysOnTheFasterForDoublingIntervals) {
  ThreadChoice choice;
  EXPECT_TRUE(choice.comparing());
  const auto two_faster = [](int threads) { return threads == 2 ? 1.0 : 1.5; };
  // The comparison alternates kWindow pairs, 2 threads first; the count stays for 2 kFirst
  // comparisons' lengths, then the next comparison, then 4 kFirst.
  const long compared = 2 * kWindow;
  EXPECT_EQ(feed(choice, compared + 2 * kFirst * compared + compared, two_faster),
            joined(joined(alternating(2, 1, kWindow), repeated(2, 2 * kFirst * compared)),
                   alternating(2, 1, kWindow)));
  EXPECT_FALSE(choice.narrow());
  EXPECT_EQ(choice.interval(), 4 * kFirst);
  for (int probe = 0; probe < 20; ++probe)
    feed(choice, (choice.interval() + 1) * compared, two_faster);
  EXPECT_EQ(choice.interval(), kLongest);
}

TEST(ThreadChoice, FallsBackToOneThreadWhenItIsFasterAndReturnsWhenTwoAreAgain) {
  ThreadChoice choice;
  const long compared = 2 * kWindow;
  const auto one_faster = [](int threads) { return threads == 1 ? 1.0 : 4.0; };
  // The first comparison switches, and the interval starts again.
  EXPECT_EQ(feed(choice, compared, one_faster), alternating(2, 1, kWindow));
  EXPECT_TRUE(choice.narrow());
  EXPECT_EQ(choice.interval(), kFirst);
  // Now on 1 thread, comparing with 2, 1 thread first.
  EXPECT_EQ(feed(choice, kFirst * compared + compared, one_faster),
            joined(repeated(1, kFirst * compared), alternating(1, 2, kWindow)));
  EXPECT_TRUE(choice.narrow());
  const auto two_faster = [](int threads) { return threads == 2 ? 1.0 : 1.5; };
  EXPECT_EQ(feed(choice, 2 * kFirst * compared + compared, two_faster),
            joined(repeated(1, 2 * kFirst * compared), alternating(1, 2, kWindow)));
  EXPECT_FALSE(choice.narrow());
  EXPECT_EQ(choice.interval(), kFirst);
}

TEST(ThreadChoice, TiesKeepTheCount) {
  ThreadChoice choice;
  feed(choice, 2 * kWindow, [](int) { return 1.0; });
  EXPECT_FALSE(choice.narrow());
  EXPECT_FALSE(choice.comparing());
}

// Short calls: the comparison goes on until each count has run kWindowSeconds.
TEST(ThreadChoice, ComparesAtLeastTheWindowsDurationOnEachCount) {
  ThreadChoice choice;
  const double call = 0x1p-13;  // 122 us, exact in binary: the sums are exact
  const long pairs = static_cast<long>(std::ceil(ThreadChoice::kWindowSeconds / call));
  ASSERT_GT(pairs, kWindow);
  const auto one_faster = [&](int threads) { return threads == 1 ? call : 2 * call; };
  EXPECT_EQ(feed(choice, 2 * pairs - 1, one_faster), joined(alternating(2, 1, pairs - 1), {2}));
  EXPECT_TRUE(choice.comparing());
  EXPECT_FALSE(choice.narrow());
  feed(choice, 1, one_faster);
  EXPECT_FALSE(choice.comparing());
  EXPECT_TRUE(choice.narrow());
}

// The comparison's totals count one slow call (a descheduled thread) fully.
TEST(ThreadChoice, ComparesTotalsOfTheWindows) {
  ThreadChoice choice;
  long wide_calls = 0;
  feed(choice, 2 * kWindow, [&](int threads) {
    if (threads == 1) return 1.2;
    return ++wide_calls == kWindow ? 1.0 + kWindow : 1.0;  // one stalled call among kWindow
  });
  EXPECT_TRUE(choice.narrow());
}

// Networks of one spring count share each kernel's choice: a new cloth of a size whose force
// has chosen one thread starts on one thread; a cloth of another size starts on two (its own
// comparison, the wider count first). Sizes no other test here uses.
TEST(ClothParallel, NetworksOfOneSizeShareTheChoice) {
  set_kernel_clock(FakeClock::read);
  set_kernel_threads(2);
  FakeClock::cost[1] = 0.5;
  const Scene first("", 56);
  Vec f(first.cloth.dofs());
  SharedThreadChoice& choice =
      shared_thread_choice(TimedKernel::force, first.cloth.springs().size(), 2);
  ASSERT_TRUE(choice.state().comparing());
  for (long call = 0; call < 2 * kWindow; ++call) first.cloth.force(0.0, first.x, first.v, f);
  EXPECT_TRUE(choice.state().narrow());
  auto first_call_threads = [](const Scene& s) {
    const long before[3] = {FakeClock::reads[0], FakeClock::reads[1], FakeClock::reads[2]};
    Vec g(s.cloth.dofs());
    s.cloth.force(0.0, s.x, s.v, g);
    return FakeClock::reads[1] > before[1] ? 1 : FakeClock::reads[2] > before[2] ? 2 : 0;
  };
  EXPECT_EQ(first_call_threads(Scene("", 56)), 1);
  EXPECT_EQ(first_call_threads(Scene("", 48)), 2);
  set_kernel_threads(1);
  set_kernel_clock(nullptr);
}

// Every call of each kernel, on 2 threads, while its choice is forced to one thread and back
// (by the injected clock), gives bitwise the serial result. A size no other test here uses, so
// that the shared choices start fresh.
TEST(ClothParallel, KernelsGiveBitwiseTheSerialResultsAcrossTheTimedSwitch) {
  const Scene s("anchor_ks=10", 72);
  const Outputs serial = evaluate(s, 1);
  set_kernel_clock(FakeClock::read);
  set_kernel_threads(2);
  const std::size_t springs = s.cloth.springs().size();
  SharedThreadChoice* choices[] = {
      &shared_thread_choice(TimedKernel::force, springs, 2),
      &shared_thread_choice(TimedKernel::jacobians, springs, 2),
      &shared_thread_choice(TimedKernel::stiffness_product, springs, 2)};
  Outputs o;
  o.f.resize(s.cloth.dofs());
  o.kp.resize(s.cloth.dofs());
  int mismatches = 0;
  for (int phase = 0; phase < 2; ++phase) {
    FakeClock::cost[1] = phase == 0 ? 0.5 : 2.0;  // one thread faster, then slower
    const bool narrow = phase == 0;
    auto chosen = [&] {
      int count = 0;
      for (SharedThreadChoice* c : choices) count += c->state().narrow() == narrow;
      return count;
    };
    for (long call = 0; chosen() < 3 && call < kMostCallsToSwitch; ++call) {
      s.cloth.force(0.0, s.x, s.v, o.f);
      s.cloth.force_jacobians(0.0, s.x, s.v, &o.K, &o.D, Stiffness::exact);
      s.cloth.apply_stiffness(0.0, s.x, s.v, Stiffness::spring_definite, s.p, o.kp);
      mismatches += !identical(serial.f, o.f) + !identical(serial.kp, o.kp) +
                    !identical(Eigen::Map<const Vec>(serial.K.valuePtr(), serial.K.nonZeros()),
                               Eigen::Map<const Vec>(o.K.valuePtr(), o.K.nonZeros())) +
                    !identical(Eigen::Map<const Vec>(serial.D.valuePtr(), serial.D.nonZeros()),
                               Eigen::Map<const Vec>(o.D.valuePtr(), o.D.nonZeros()));
    }
    EXPECT_EQ(chosen(), 3) << "phase " << phase;
  }
  set_kernel_threads(1);
  set_kernel_clock(nullptr);
  EXPECT_EQ(mismatches, 0);
}

TEST(ClothParallel, ThreadCountIsOptInAndClamped) {
  EXPECT_EQ(kernel_threads(), 1);
  set_kernel_threads(0);
  EXPECT_EQ(kernel_threads(), 1);
  set_kernel_threads(1);
}

}  // namespace
}  // namespace odestudy
