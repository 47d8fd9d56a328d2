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

}  // namespace odestudy
