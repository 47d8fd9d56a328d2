// The arithmetic throughputs with AVX2 registers (arithmetic.inc), the floors of the spring
// kernels' AVX2 version. Compiled with -mavx2 -mno-fma (bench/CMakeLists.txt) and called only
// where the processor has AVX2.
#include "bench/arithmetic.hpp"

#include <time.h>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace odestudy::bench {

#if defined(__AVX2__)
namespace {

using Lanes = __m256d;
constexpr int kLanes = 4;
Lanes load(const double* a) {
  return _mm256_load_pd(a);
}
void store(double* a, Lanes v) {
  _mm256_store_pd(a, v);
}
Lanes splat(double c) {
  return _mm256_set1_pd(c);
}
Lanes lane_sqrt(Lanes a) {
  return _mm256_sqrt_pd(a);
}

#include "bench/arithmetic.inc"

}  // namespace

bool avx2_arithmetic(Arithmetic& out) {
  out = measure_arithmetic();
  return true;
}
#else
bool avx2_arithmetic(Arithmetic& /*out*/) {
  return false;
}
#endif

}  // namespace odestudy::bench
