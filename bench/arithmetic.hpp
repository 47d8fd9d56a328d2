// One core's arithmetic throughputs with the registers of a version of the spring kernels
// (problems/network/spring_kernels.hpp), for the benchmarks' floors (bench_support.hpp).
#pragma once

namespace odestudy::bench {

struct Arithmetic {
  double flops = 0.0;    // multiply and add (not fused) throughput [flop/s]
  double sqrts = 0.0;    // square roots per second
  double divides = 0.0;  // divisions per second
};

// SSE2 registers (the kernels' baseline).
Arithmetic baseline_arithmetic();
// AVX2 registers into `out`; false where the build has no AVX2 version. Call only on a
// processor with AVX2.
bool avx2_arithmetic(Arithmetic& out);

}  // namespace odestudy::bench
