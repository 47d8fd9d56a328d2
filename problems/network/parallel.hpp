// The thread count of the spring-network kernels (force, K and D assembly, matrix-free K p) and
// of the CG products (integrators/linearized_implicit.hpp). One unless set: the parallel
// kernels are opt-in. Whatever the count, the results are bitwise identical (see
// spring_network.hpp), which is what lets each kernel choose its count by timing itself
// (ThreadChoice below): on a machine whose cores are busy a kernel falls back to one thread.
#pragma once

#include <cstddef>
#include <mutex>

namespace odestudy {

int kernel_threads();
// Clamped to [1, number of processors]; 1 without OpenMP. Also sets Eigen's thread count,
// which its sparse row-major products use.
void set_kernel_threads(int threads);

// OpenMP's waiting threads spin by default (libgomp: some 300 000 polls after every parallel
// loop), which on a machine whose cores are busy takes a core's share from the thread doing
// the work: measured, baraff-witkin on the n = 32 cloth with --threads 2 took 31 s instead of
// 5 s on one thread while other processes kept both cores busy, and 2.8 s with passive waiting.
// The runtime reads OMP_WAIT_POLICY once, when it is loaded, so a program that wants passive
// waiting must have it in its environment from the start: this re-executes the running
// program (Linux, /proc/self/exe) with OMP_WAIT_POLICY=passive unless the environment names a
// policy already (OMP_WAIT_POLICY=active keeps spinning). Returns only if nothing was done or
// the re-execution failed; call it first thing in main().
void use_passive_waiting(char** argv);

// The thread count of one kernel, chosen by timing it. A parallel call lasts tens to hundreds of
// microseconds against a scheduler slice of milliseconds, so on a machine whose cores are busy
// a descheduled thread holding its share stalls the whole call (measured, bench_kernels with a
// busy loop on every core: 2 threads up to 4.4 times slower than 1). The results are bitwise
// the same on any thread count, so a kernel may switch freely. A comparison alternates the
// calls between the chosen count and the other (one thread, or kernel_threads()), the chosen
// first, so that both see the same load, until each has run at least kWindow calls and
// kWindowSeconds (several scheduler slices, so that a descheduling is sampled at its rate, not
// by luck); the count with the lower mean time a call is kept (the mean is what a run pays; a
// descheduled call counts fully; a tie keeps the count). A comparison that keeps the count
// doubles the interval (up to kLongestInterval), one that switches sets it to kFirstInterval;
// then the chosen count runs alone for interval() times as many calls as the comparison had.
// On a quiet machine the slower count's calls are thus at most 1 / (2 (kLongestInterval + 1))
// of all, and a load that comes or goes is followed within a few comparisons' lengths at best,
// a few kLongestInterval at worst. The first calls are a comparison, starting on
// kernel_threads().
// One ThreadChoice is not for concurrent use; SharedThreadChoice below is.
class ThreadChoice {
 public:
  static constexpr int kWindow = 4;
  static constexpr double kWindowSeconds = 4e-3;
  static constexpr long kFirstInterval = 4;
  static constexpr long kLongestInterval = 128;

  // The thread count of the next call when at most `most` are allowed.
  int next(int most) const;
  // The duration of a call made on `threads` threads (a count next() gave).
  void record(int threads, double seconds);

  bool narrow() const { return narrow_; }  // one thread chosen over kernel_threads()
  long interval() const { return interval_; }
  bool comparing() const { return staying_ == 0; }

 private:
  bool narrow_ = false;
  long interval_ = kFirstInterval;
  long staying_ = 0;  // calls left on the chosen count alone; 0 while comparing
  // The comparison's calls and seconds, [0] on the chosen count, [1] on the other.
  long calls_[2] = {0, 0};
  double seconds_[2] = {0.0, 0.0};
};

// The kernels timed by with_chosen_threads; a choice is shared by the calls of one kind on work
// of one size in the process (spring count, unknowns), whatever network or solver makes them.
enum class TimedKernel { force, jacobians, stiffness_product, cg_iteration };

// A ThreadChoice behind a mutex: every network and CG workspace of one kind and size uses the
// same one, so that a new cloth of a size already run (a benchmark repetition, a session of the
// live server, the next run of a sweep) starts from what the earlier ones measured instead of
// a new comparison.
class SharedThreadChoice {
 public:
  int next(int most);
  void record(int threads, double seconds);
  ThreadChoice state();

 private:
  std::mutex mutex_;
  ThreadChoice choice_;
};

// The process's choice for `kernel` on work of `size` with at most `most` threads (created on
// first use, kept for the process's life: a run meets a few sizes).
SharedThreadChoice& shared_thread_choice(TimedKernel kernel, std::size_t size, int most);

// Sets kernel_threads() (and Eigen's count) to `threads` for its lifetime, then restores it.
class ScopedKernelThreads {
 public:
  explicit ScopedKernelThreads(int threads);
  ~ScopedKernelThreads();
  ScopedKernelThreads(const ScopedKernelThreads&) = delete;
  ScopedKernelThreads& operator=(const ScopedKernelThreads&) = delete;

 private:
  int saved_;
};

// The clock with_chosen_threads times calls with, in seconds: the steady clock, unless a test
// sets another (nullptr: the steady clock again) to force the choice one way or the other.
using KernelClock = double (*)();
void set_kernel_clock(KernelClock clock);
double kernel_clock();

// Runs call() on the thread count that the shared choice of (kernel, size) gives,
// kernel_threads() seeing that count inside, and records its duration. Nothing is timed on one
// allowed thread.
template <class Call>
void with_chosen_threads(TimedKernel kernel, std::size_t size, const Call& call) {
  const int most = kernel_threads();
  if (most == 1) {
    call();
    return;
  }
  SharedThreadChoice& choice = shared_thread_choice(kernel, size, most);
  const int threads = choice.next(most);
  const ScopedKernelThreads scope(threads);
  const double start = kernel_clock();
  call();
  choice.record(threads, kernel_clock() - start);
}

}  // namespace odestudy
