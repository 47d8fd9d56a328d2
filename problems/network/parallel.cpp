#include "odestudy/problems/network/parallel.hpp"

#include <Eigen/Core>

#include <algorithm>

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
