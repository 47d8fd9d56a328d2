// The thread count of the spring-network kernels (force, K and D assembly, matrix-free K p) and
// of the CG products (integrators/linearized_implicit.hpp). One unless set: the parallel
// kernels are opt-in, because on an oversubscribed machine (a parallel ctest, a shared build
// host) every barrier between spring colours can wait a whole scheduler slice for a descheduled
// thread. Whatever the count, the results are bitwise identical (see spring_network.hpp).
#pragma once

namespace odestudy {

int kernel_threads();
// Clamped to [1, number of processors]; 1 without OpenMP. Also sets Eigen's thread count,
// which its sparse row-major products use.
void set_kernel_threads(int threads);

}  // namespace odestudy
