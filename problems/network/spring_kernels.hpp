// The per-spring arithmetic of the spring network's force and matrix-free product
// (spring_network.hpp), in one version per instruction set, chosen at run time:
//
//   baseline  SSE2 (every x86-64 processor): two springs per register
//   avx2      four springs per register (compiled with -mavx2, without FMA)
//
// Both versions are compiled from one source (spring_lanes.inc) and do, in every lane, the
// operations of the scalar code in the same order; the lanes' arithmetic (+, -, *, /, sqrt) is
// correctly rounded like the scalar one and nothing is contracted into a fused multiply-add
// (-ffp-contract=off), so the two give bitwise the same results (tests/test_spring_kernels.cpp).
// The avx2 version is used where the processor has AVX2, unless the environment variable
// ODESTUDY_KERNELS=baseline (read once, at the first kernel call) or set_kernel_isa() says
// otherwise.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace odestudy {

enum class KernelIsa { baseline, avx2 };

// The version the kernels use.
KernelIsa kernel_isa();
// Selects a version for the kernels' following calls; false (and nothing changed) when the
// processor or the build lacks it.
bool set_kernel_isa(KernelIsa isa);
std::string_view kernel_isa_name(KernelIsa isa);

namespace spring_kernels {

// The springs a chunk kernel reads, in list order; k = ks / s of the law.
struct Springs {
  const std::int32_t* i;
  const std::int32_t* j;
  const double* k;
  const double* kd;
  const double* l0;
};

// The springs of a chunk; a force or product chunk's result for spring s, 3 numbers, is at
// out[kResult (s - begin)], a stride of 4 doubles, so that a particle adds it with one 2-lane
// and one scalar operation.
constexpr std::size_t kChunk = 64;
constexpr std::size_t kResult = 4;

// The notes' spring-damper force on i of springs [begin, end) (at most kChunk):
// f_i = (k (L - l0) + kd (u . r)) r, r = d * (1 / L), d = x_j - x_i, u = v_j - v_i.
using ForceChunk = void (*)(const Springs& springs, const double* x, const double* v,
                            std::size_t begin, std::size_t end, double* out);
// The same force of springs [begin, end) (any number) added to f at particle i and subtracted
// at j, spring after spring in list order (the order of the one-thread sum).
using ForceAccumulate = void (*)(const Springs& springs, const double* x, const double* v,
                                 std::size_t begin, std::size_t end, double* f);
// K_ij (p_j - p_i) of springs [begin, end): the spring block, transverse term clamped at 0 if
// `clamp` (Stiffness::spring_definite), plus the damper's position block if `damper`
// (Stiffness::exact).
using ProductChunk = void (*)(const Springs& springs, const double* x, const double* v,
                              const double* p, bool clamp, bool damper, std::size_t begin,
                              std::size_t end, double* out);
// The same added to out at particle i and subtracted at j, as ForceAccumulate.
using ProductAccumulate = void (*)(const Springs& springs, const double* x, const double* v,
                                   const double* p, bool clamp, bool damper, std::size_t begin,
                                   std::size_t end, double* out);

// The K_ij block (K != nullptr; clamp and damper as above) and D_ij = kd r r^T block
// (D != nullptr) of springs [begin, end) (at most kChunk): entry q of the column-major block of
// spring s at K[q * kChunk + s - begin], D[q * kChunk + s - begin].
using BlocksChunk = void (*)(const Springs& springs, const double* x, const double* v,
                             std::size_t begin, std::size_t end, bool clamp, bool damper, double* K,
                             double* D);

struct Kernels {
  ForceChunk force;
  ForceAccumulate force_accumulate;
  ProductChunk product;
  ProductAccumulate product_accumulate;
  BlocksChunk blocks;
};

// The chosen version's kernels.
const Kernels& chosen();

}  // namespace spring_kernels
}  // namespace odestudy
