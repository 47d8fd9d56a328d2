// What the benchmark binaries share: the cloth at a given size in a stretched, moving state,
// the thread count, and the machine's own ceilings measured by the running binary (memory
// bandwidth by a STREAM triad, arithmetic by independent multiply-add chains, square roots
// and divisions by independent loops), from which each kernel's roofline floor is computed.
#pragma once

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include "bench/arithmetic.hpp"
#include "odestudy/integrators/integrator.hpp"
#include "odestudy/problems/cloth/cloth.hpp"

namespace odestudy::bench {

// The benchmarked sizes (particles per side).
inline constexpr int kSizes[] = {16, 32, 64, 128, 256};

// The default cloth with n x n particles and the given extra settings ("name=value").
std::unique_ptr<Cloth> make_cloth(int n, const std::vector<std::string>& settings = {});

// y = [x; v] with every particle moved off its rest position and moving, deterministically,
// so that springs are stretched or compressed and dampers act (the rest state is special).
Vec stirred_state(const Cloth& cloth);

// The OpenMP thread count for the kernels that follow (1 without OpenMP); returns what is set.
int set_threads(int threads);
int max_threads();

// Ceilings of this machine, measured once per process (median of several runs) on first use.
struct Machine {
  double bandwidth[3] = {0, 0, 0};  // triad bytes/s (STREAM count, 24 B/element) by threads 1, 2
  // Per core with the registers of the spring kernels' versions (arithmetic.hpp).
  Arithmetic baseline;
  Arithmetic avx2;
  bool has_avx2 = false;
};
const Machine& machine();

// What one kernel call moves and computes, counted from its code (see each kernel).
struct KernelCost {
  double bytes = 0.0;  // compulsory memory traffic, STREAM convention (no write-allocate)
  double flops = 0.0;  // additions, subtractions and multiplications
  double sqrts = 0.0;
  double divides = 0.0;
};

// The floor of a call: the larger of its traffic over the bandwidth and its arithmetic over
// the throughputs (the divider does square roots and divisions, the adders and multipliers the
// rest), on `threads` cores.
double floor_seconds(const KernelCost& cost, int threads);

// Sets the counters every kernel benchmark reports: springs/s (items), ns per spring, bytes,
// flops, square roots and divisions per spring, the floor per call and time / floor.
void report_kernel(benchmark::State& state, const KernelCost& cost, double springs, int threads,
                   double seconds);

// Wall time of the timed loop, for counters derived from it (Google Benchmark's own time is
// not visible to the benchmark body).
class Stopwatch {
 public:
  void start() { begin_ = std::chrono::steady_clock::now(); }
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - begin_).count();
  }

 private:
  std::chrono::steady_clock::time_point begin_;
};

// The medians [s] of two computations timed alternately.
struct Medians {
  double a = 0.0;
  double b = 0.0;
};

inline double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// The calling thread's CPU time [s]: on a loaded machine, unlike wall time, it leaves out the
// slices the thread waited for a core.
inline double thread_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Runs a() then b() once each per iteration of the benchmark loop, after one warm-up call
// each, timing every call in the thread's CPU time: two one-thread computations side by side
// under the same machine state.
template <class A, class B>
Medians alternate(benchmark::State& state, const A& a, const B& b) {
  a();
  b();
  std::vector<double> ta, tb;
  for (auto _ : state) {
    double t0 = thread_seconds();
    a();
    benchmark::ClobberMemory();
    double t1 = thread_seconds();
    ta.push_back(t1 - t0);
    b();
    benchmark::ClobberMemory();
    tb.push_back(thread_seconds() - t1);
  }
  return {median(ta), median(tb)};
}

// Internal steps taken since init() by an adaptive SUNDIALS integrator (CVODE, ARKODE), from
// its own counters; 0 for any other integrator.
long adaptive_internal_steps(const Integrator& integrator);

// Prints the machine ceilings into the benchmark context (so they land in the JSON output)
// and runs the registered benchmarks; the main() of every binary.
int run_benchmarks(int argc, char** argv);

}  // namespace odestudy::bench
