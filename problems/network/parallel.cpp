#include "odestudy/problems/network/parallel.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <map>
#include <tuple>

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
  const bool other = staying_ == 0 && calls_[1] < calls_[0];  // alternate, the chosen first
  return narrow_ != other ? 1 : most;
}

void ThreadChoice::record(int threads, double seconds) {
  if (staying_ > 0) {
    --staying_;
    return;
  }
  const int k = (threads == 1) != narrow_ ? 1 : 0;
  ++calls_[k];
  seconds_[k] += seconds;
  if (calls_[0] != calls_[1] || calls_[0] < kWindow || seconds_[0] < kWindowSeconds ||
      seconds_[1] < kWindowSeconds)
    return;
  // As many calls on each: the totals compare the means.
  const bool other_faster = seconds_[1] < seconds_[0];
  if (other_faster) {
    narrow_ = !narrow_;
    interval_ = kFirstInterval;
  } else {
    interval_ = std::min(2 * interval_, kLongestInterval);
  }
  staying_ = interval_ * (calls_[0] + calls_[1]);
  calls_[0] = calls_[1] = 0;
  seconds_[0] = seconds_[1] = 0.0;
}

int SharedThreadChoice::next(int most) {
  const std::lock_guard<std::mutex> lock(mutex_);
  return choice_.next(most);
}

void SharedThreadChoice::record(int threads, double seconds) {
  const std::lock_guard<std::mutex> lock(mutex_);
  choice_.record(threads, seconds);
}

ThreadChoice SharedThreadChoice::state() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return choice_;
}

SharedThreadChoice& shared_thread_choice(TimedKernel kernel, std::size_t size, int most) {
  static std::mutex mutex;
  static std::map<std::tuple<TimedKernel, std::size_t, int>, SharedThreadChoice> choices;
  const std::lock_guard<std::mutex> lock(mutex);
  return choices.try_emplace({kernel, size, most}).first->second;  // map nodes stay in place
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
