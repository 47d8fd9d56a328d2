#include "odestudy/problems/network/parallel.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cstdlib>

#if defined(__linux__)
#include <unistd.h>
#endif

#ifdef _OPENMP
#include <omp.h>
#endif

namespace odestudy {

namespace {

int& threads() {
  // Eigen would otherwise use every OpenMP thread from the start.
  static int count = (Eigen::setNbThreads(1), 1);
  return count;
}

double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

KernelClock& clock() {
  static KernelClock c = steady_seconds;
  return c;
}

}  // namespace

void set_kernel_clock(KernelClock c) {
  clock() = c != nullptr ? c : steady_seconds;
}

double kernel_clock() {
  return clock()();
}

int kernel_threads() {
  return threads();
}

int ThreadChoice::next(int most) const {
  return narrow_ != probing() ? 1 : most;
}

void ThreadChoice::record(double seconds) {
  ++calls_;
  if (calls_ <= interval_) {
    if (calls_ > interval_ - kWindow) chosen_time_ += seconds;
    return;
  }
  probe_time_ += seconds;
  if (calls_ < interval_ + kWindow) return;
  if (probe_time_ < chosen_time_) {
    narrow_ = !narrow_;
    interval_ = kFirstInterval;
  } else {
    interval_ = std::min(2 * interval_, kLongestInterval);
  }
  calls_ = 0;
  chosen_time_ = probe_time_ = 0.0;
}

ScopedKernelThreads::ScopedKernelThreads(int count) : saved_(threads()) {
  threads() = count;
  Eigen::setNbThreads(count);
}

ScopedKernelThreads::~ScopedKernelThreads() {
  threads() = saved_;
  Eigen::setNbThreads(saved_);
}

void use_passive_waiting(char** argv) {
#if defined(_OPENMP) && defined(__linux__)
  if (std::getenv("OMP_WAIT_POLICY") != nullptr) return;
  if (setenv("OMP_WAIT_POLICY", "passive", 1) != 0) return;
  execv("/proc/self/exe", argv);
  unsetenv("OMP_WAIT_POLICY");  // execv failed: go on as we were
#else
  (void)argv;
#endif
}

void set_kernel_threads(int count) {
#ifdef _OPENMP
  threads() = std::clamp(count, 1, omp_get_num_procs());
#else
  threads() = 1;
  (void)count;
#endif
  Eigen::setNbThreads(threads());
}

}  // namespace odestudy
