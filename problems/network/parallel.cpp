#include "odestudy/problems/network/parallel.hpp"

#include <Eigen/Core>

#include <algorithm>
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

}  // namespace

int kernel_threads() {
  return threads();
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
