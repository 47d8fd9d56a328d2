// The baseline version of the spring kernels (two springs per SSE2 register) and the choice
// between the versions (spring_kernels.hpp).
#include "odestudy/problems/network/spring_kernels.hpp"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace odestudy {
namespace spring_kernels {

// The AVX2 version (spring_kernels_avx2.cpp), nullptr where the build has none.
const Kernels* avx2_kernels();

namespace {

#if defined(__SSE2__)
#include "particle_add.inc"

// Two doubles in the lanes of one SSE2 register (every x86-64 processor has them).
struct LaneOps {
  using T = __m128d;
  using Lanes = T;
  static constexpr std::size_t kLanes = 2;
  static Lanes load(const double* a) { return _mm_loadu_pd(a); }
  static void gather3(const double* base, const std::int32_t* idx, Lanes* out) {
    const double* a = base + 3 * static_cast<std::ptrdiff_t>(idx[0]);
    const double* b = base + 3 * static_cast<std::ptrdiff_t>(idx[1]);
    for (int q = 0; q < 3; ++q) out[q] = _mm_set_pd(b[q], a[q]);
  }
  static void store(Lanes a, double* out) { _mm_storeu_pd(out, a); }
  static void store3(const Lanes* a, double* out) {
    _mm_storeu_pd(out, _mm_unpacklo_pd(a[0], a[1]));
    _mm_store_sd(out + 2, a[2]);
    _mm_storeu_pd(out + 4, _mm_unpackhi_pd(a[0], a[1]));
    _mm_storeh_pd(out + 6, a[2]);
  }
  static void accumulate3(const Lanes* a, const std::int32_t* i, const std::int32_t* j, double* f) {
    const Lanes xy[2] = {_mm_unpacklo_pd(a[0], a[1]), _mm_unpackhi_pd(a[0], a[1])};
    const Lanes z[2] = {a[2], _mm_unpackhi_pd(a[2], a[2])};
    for (int l = 0; l < 2; ++l) {
      add_to_particle(f + 3 * static_cast<std::ptrdiff_t>(i[l]), xy[l], z[l], false);
      add_to_particle(f + 3 * static_cast<std::ptrdiff_t>(j[l]), xy[l], z[l], true);
    }
  }
  static Lanes sqrt_of(Lanes a) { return _mm_sqrt_pd(a); }
  static Lanes like(double c) { return _mm_set1_pd(c); }
  static Lanes less(Lanes a, Lanes b) { return _mm_cmplt_pd(a, b); }
  static Lanes equal(Lanes a, Lanes b) { return _mm_cmpeq_pd(a, b); }
  static Lanes select(Lanes m, Lanes a, Lanes b) {
    return _mm_or_pd(_mm_and_pd(m, a), _mm_andnot_pd(m, b));
  }
};
#else
// Elsewhere two doubles in the compiler's generic vectors, lane by lane where it has no
// vector operation.
struct LaneOps {
  using T = double __attribute__((vector_size(16)));
  using Lanes = T;
  static constexpr std::size_t kLanes = 2;
  using Mask = std::int64_t __attribute__((vector_size(16)));
  static Lanes load(const double* a) { return Lanes{a[0], a[1]}; }
  static void gather3(const double* base, const std::int32_t* idx, Lanes* out) {
    const double* a = base + 3 * static_cast<std::ptrdiff_t>(idx[0]);
    const double* b = base + 3 * static_cast<std::ptrdiff_t>(idx[1]);
    for (int q = 0; q < 3; ++q) out[q] = Lanes{a[q], b[q]};
  }
  static void store(Lanes a, double* out) { out[0] = a[0], out[1] = a[1]; }
  static void store3(const Lanes* a, double* out) {
    for (int q = 0; q < 3; ++q) out[q] = a[q][0], out[4 + q] = a[q][1];
  }
  static void accumulate3(const Lanes* a, const std::int32_t* i, const std::int32_t* j, double* f) {
    for (int l = 0; l < 2; ++l) {
      double* fi = f + 3 * static_cast<std::ptrdiff_t>(i[l]);
      double* fj = f + 3 * static_cast<std::ptrdiff_t>(j[l]);
      for (int q = 0; q < 3; ++q) fi[q] = fi[q] + a[q][l];
      for (int q = 0; q < 3; ++q) fj[q] = fj[q] - a[q][l];
    }
  }
  static Lanes sqrt_of(Lanes a) { return Lanes{std::sqrt(a[0]), std::sqrt(a[1])}; }
  static Lanes like(double c) { return Lanes{c, c}; }
  static Mask less(Lanes a, Lanes b) { return a < b; }
  static Mask equal(Lanes a, Lanes b) { return a == b; }
  static Lanes select(Mask m, Lanes a, Lanes b) { return m ? a : b; }
};
#endif

#include "spring_lanes.inc"

constexpr Kernels kBaseline{force_chunk, force_accumulate, product_chunk, product_accumulate,
                            blocks_chunk};

bool processor_has_avx2() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_cpu_init();  // the choice may be made in a static initializer
  return __builtin_cpu_supports("avx2") != 0;
#else
  return false;
#endif
}

const Kernels* kernels_of(KernelIsa isa) {
  if (isa == KernelIsa::baseline) return &kBaseline;
  return processor_has_avx2() ? avx2_kernels() : nullptr;
}

// The widest version the processor has, unless ODESTUDY_KERNELS=baseline.
const Kernels* default_kernels() {
  const char* forced = std::getenv("ODESTUDY_KERNELS");
  if (forced != nullptr && std::strcmp(forced, "baseline") == 0) return &kBaseline;
  const Kernels* avx2 = kernels_of(KernelIsa::avx2);
  return avx2 != nullptr ? avx2 : &kBaseline;
}

std::atomic<const Kernels*>& chosen_kernels() {
  static std::atomic<const Kernels*> chosen{default_kernels()};
  return chosen;
}

}  // namespace

const Kernels& chosen() {
  return *chosen_kernels().load(std::memory_order_relaxed);
}

}  // namespace spring_kernels

KernelIsa kernel_isa() {
  return &spring_kernels::chosen() == &spring_kernels::kBaseline ? KernelIsa::baseline
                                                                 : KernelIsa::avx2;
}

bool set_kernel_isa(KernelIsa isa) {
  const spring_kernels::Kernels* k = spring_kernels::kernels_of(isa);
  if (k == nullptr) return false;
  spring_kernels::chosen_kernels().store(k, std::memory_order_relaxed);
  return true;
}

std::string_view kernel_isa_name(KernelIsa isa) {
  return isa == KernelIsa::baseline ? "baseline" : "avx2";
}

}  // namespace odestudy
