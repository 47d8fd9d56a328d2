// The AVX2 version of the spring kernels (spring_kernels.hpp): four springs per register. Compiled
// with -mavx2 -ffp-contract=off (CMakeLists.txt) and called only on a processor that has AVX2; the
// file includes no header whose inline functions another translation unit shares, and defines its
// code in an unnamed namespace (spring_lanes.inc).
#include "odestudy/problems/network/spring_kernels.hpp"

#include <cmath>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace odestudy::spring_kernels {

#if defined(__AVX2__)
namespace {

#include "particle_add.inc"

struct LaneOps {
  using T = __m256d;
  using Lanes = T;
  static constexpr std::size_t kLanes = 4;
  static Lanes load(const double* a) { return _mm256_loadu_pd(a); }
  // Particles 0 and 2's (x, y) in one register, 1 and 3's in another, unpacked into the x and
  // y lanes; the z apart (four loads; a gather instruction is slower on some processors).
  static void gather3(const double* base, const std::int32_t* idx, Lanes* out) {
    const double* p[4];
    for (int l = 0; l < 4; ++l) p[l] = base + 3 * static_cast<std::ptrdiff_t>(idx[l]);
    const Lanes xy02 = _mm256_set_m128d(_mm_loadu_pd(p[2]), _mm_loadu_pd(p[0]));
    const Lanes xy13 = _mm256_set_m128d(_mm_loadu_pd(p[3]), _mm_loadu_pd(p[1]));
    out[0] = _mm256_unpacklo_pd(xy02, xy13);
    out[1] = _mm256_unpackhi_pd(xy02, xy13);
    const __m128d z01 = _mm_loadh_pd(_mm_load_sd(p[0] + 2), p[1] + 2);
    const __m128d z23 = _mm_loadh_pd(_mm_load_sd(p[2] + 2), p[3] + 2);
    out[2] = _mm256_set_m128d(z23, z01);
  }
  static void store(Lanes a, double* out) { _mm256_storeu_pd(out, a); }
  // x, y, z of four springs transposed into four (x, y, z, 0).
  static void store3(const Lanes* a, double* out) {
    const Lanes xy02 = _mm256_unpacklo_pd(a[0], a[1]);
    const Lanes xy13 = _mm256_unpackhi_pd(a[0], a[1]);
    const Lanes z02 = _mm256_unpacklo_pd(a[2], _mm256_setzero_pd());
    const Lanes z13 = _mm256_unpackhi_pd(a[2], _mm256_setzero_pd());
    _mm256_storeu_pd(out, _mm256_permute2f128_pd(xy02, z02, 0x20));
    _mm256_storeu_pd(out + 4, _mm256_permute2f128_pd(xy13, z13, 0x20));
    _mm256_storeu_pd(out + 8, _mm256_permute2f128_pd(xy02, z02, 0x31));
    _mm256_storeu_pd(out + 12, _mm256_permute2f128_pd(xy13, z13, 0x31));
  }
  // x, y, z of four springs transposed into four (x, y) and four z, added in lane order.
  static void accumulate3(const Lanes* a, const std::int32_t* i, const std::int32_t* j, double* f) {
    const Lanes xy02 = _mm256_unpacklo_pd(a[0], a[1]);
    const Lanes xy13 = _mm256_unpackhi_pd(a[0], a[1]);
    const __m128d z01 = _mm256_castpd256_pd128(a[2]);
    const __m128d z23 = _mm256_extractf128_pd(a[2], 1);
    const __m128d xy[4] = {_mm256_castpd256_pd128(xy02), _mm256_castpd256_pd128(xy13),
                           _mm256_extractf128_pd(xy02, 1), _mm256_extractf128_pd(xy13, 1)};
    const __m128d z[4] = {z01, _mm_unpackhi_pd(z01, z01), z23, _mm_unpackhi_pd(z23, z23)};
    for (int l = 0; l < 4; ++l) {
      add_to_particle(f + 3 * static_cast<std::ptrdiff_t>(i[l]), xy[l], z[l], false);
      add_to_particle(f + 3 * static_cast<std::ptrdiff_t>(j[l]), xy[l], z[l], true);
    }
  }
  static Lanes sqrt_of(Lanes a) { return _mm256_sqrt_pd(a); }
  static Lanes like(double c) { return _mm256_set1_pd(c); }
  static Lanes less(Lanes a, Lanes b) { return _mm256_cmp_pd(a, b, _CMP_LT_OQ); }
  static Lanes equal(Lanes a, Lanes b) { return _mm256_cmp_pd(a, b, _CMP_EQ_OQ); }
  static Lanes select(Lanes m, Lanes a, Lanes b) { return _mm256_blendv_pd(b, a, m); }
};

#include "spring_lanes.inc"

constexpr Kernels kAvx2{force_chunk, force_accumulate, product_chunk, product_accumulate,
                        blocks_chunk};

}  // namespace

const Kernels* avx2_kernels() {
  return &kAvx2;
}
#else
const Kernels* avx2_kernels() {
  return nullptr;
}
#endif

}  // namespace odestudy::spring_kernels
