// The thread count of the spring-network kernels (force, K and D assembly, matrix-free K p) and
// of the CG products (integrators/linearized_implicit.hpp). One unless set: the parallel
// kernels are opt-in. Whatever the count, the results are bitwise identical (see
// spring_network.hpp), which is what lets each kernel choose its count by timing itself
// (ThreadChoice below): on a machine whose cores are busy a kernel falls back to one thread.
#pragma once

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
// the same on any thread count, so a kernel may switch freely: it runs on kernel_threads(),
// and every interval calls it runs kWindow calls on the other count (one thread, or back to
// kernel_threads()) and keeps the count whose kWindow calls took less time in total (the mean
// is what a run pays; a descheduled call counts fully). The interval starts at kFirstInterval
// and doubles up to kLongestInterval while the count stays, so that on a quiet machine the
// probes of the slower count cost at most kWindow / kLongestInterval of its extra time; a
// switch starts the interval again, so that a load that comes or goes is followed within
// kFirstInterval calls at best, a few kLongestInterval at worst.
// Not for concurrent calls of one kernel (like the kernels' own scratch buffers).
class ThreadChoice {
 public:
  static constexpr int kWindow = 4;
  static constexpr long kFirstInterval = 32;
  static constexpr long kLongestInterval = 1024;

  // The thread count of the next call when at most `most` are allowed.
  int next(int most) const;
  // The duration of the call just made with next(most) threads.
  void record(double seconds);

  bool narrow() const { return narrow_; }  // one thread chosen over kernel_threads()
  long interval() const { return interval_; }

 private:
  bool probing() const { return calls_ >= interval_; }
  bool narrow_ = false;
  long interval_ = kFirstInterval;
  long calls_ = 0;            // since the last probe; the probe's calls counted beyond interval_
  double chosen_time_ = 0.0;  // the last kWindow calls before the probe
  double probe_time_ = 0.0;
};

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

// Runs call() on the thread count `choice` gives, kernel_threads() seeing that count inside,
// and records its duration. Nothing is timed on one allowed thread.
template <class Call>
void with_chosen_threads(ThreadChoice& choice, const Call& call) {
  const int most = kernel_threads();
  if (most == 1) {
    call();
    return;
  }
  const ScopedKernelThreads scope(choice.next(most));
  const double start = kernel_clock();
  call();
  choice.record(kernel_clock() - start);
}

}  // namespace odestudy
