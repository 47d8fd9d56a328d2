// The spring network's per-spring arithmetic (spring_kernels.hpp), written once for a scalar
// double and for a register of lanes. Included by spring_kernels.cpp (SSE2) and
// spring_kernels_avx2.cpp (AVX2), each inside an unnamed namespace, after defining
//   LaneOps   the register type T, its number of doubles kLanes and its operations: load
//             (kLanes consecutive doubles), gather3 (out[q] lane l = base[3 idx[l] + q], q < 3,
//             l < kLanes: the three coordinates of kLanes particles), store, store3 (lane l
//             of a[q] to out[4 l + q], q < 3: kLanes springs' vectors, one per 4 doubles),
//             accumulate3 (for l = 0 .. kLanes - 1 in turn: lane l of a[q] added to
//             f[3 i[l] + q] and subtracted from f[3 j[l] + q], q < 3, as add_to() does it),
//             sqrt_of, like (a constant in every lane), less, equal, select
// so that nothing defined here is shared between the two (no inline function compiled with
// AVX2 can be picked by the linker for the baseline). Every lane does the operations of the
// scalar code in the same order. The templates take the operations O (ScalarOps or LaneOps),
// not the register type, whose attributes a template argument would drop.

// o[0 .. 2] += r[0 .. 2], or -= with `j_side`: a spring's result added to its particle i or
// subtracted from its particle j.
inline void add_to(double* o, const double* r, bool j_side) {
  for (int c = 0; c < 3; ++c) o[c] = j_side ? o[c] - r[c] : o[c] + r[c];
}

struct ScalarOps {
  using T = double;
  static constexpr std::size_t kLanes = 1;
  static double load(const double* a) { return *a; }
  static void gather3(const double* base, const std::int32_t* idx, double* out) {
    const double* b = base + 3 * static_cast<std::ptrdiff_t>(*idx);
    for (int q = 0; q < 3; ++q) out[q] = b[q];
  }
  static void store(double a, double* out) { *out = a; }
  static void store3(const double* a, double* out) {
    for (int q = 0; q < 3; ++q) out[q] = a[q];
  }
  static void accumulate3(const double* a, const std::int32_t* i, const std::int32_t* j,
                          double* f) {
    add_to(f + 3 * static_cast<std::ptrdiff_t>(*i), a, false);
    add_to(f + 3 * static_cast<std::ptrdiff_t>(*j), a, true);
  }
  static double sqrt_of(double a) { return std::sqrt(a); }
  static double like(double c) { return c; }
  static bool less(double a, double b) { return a < b; }
  static bool equal(double a, double b) { return a == b; }
  static double select(bool m, double a, double b) { return m ? a : b; }
};

template <class O, class T = typename O::T>
T dot3(const T* a, const T* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// c_j - c_i of a spring's endpoints, component by component.
template <class O, class T = typename O::T>
[[gnu::always_inline]] inline void difference(const double* c, const std::int32_t* i,
                                              const std::int32_t* j, T* out) {
  T ci[3], cj[3];
  O::gather3(c, i, ci);
  O::gather3(c, j, cj);
  for (int q = 0; q < 3; ++q) out[q] = cj[q] - ci[q];
}

// One spring's geometry, the quantities its force and Jacobian blocks share (problems/spring.hpp
// with r = d / L computed as d * (1 / L): one square root and one division a spring).
template <class O>
struct SpringGeometry {
  using T = typename O::T;
  T d[3];  // x_j - x_i
  T L;
  T inv_L;
  T r[3];  // d / L
  explicit SpringGeometry(const T* dx) {
    for (int c = 0; c < 3; ++c) d[c] = dx[c];
    L = O::sqrt_of(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    inv_L = O::like(1.0) / L;
    for (int c = 0; c < 3; ++c) r[c] = d[c] * inv_L;
  }
};

// K_ij = a I + b r r^T + e r w^T of a spring and its damper's position term:
//   spring  k [ t (I - r r^T) + r r^T ] = k t I + k (1 - t) r r^T,  t = 1 - l0 / L (clamped at 0
//           with `clamp`, Stiffness::spring_definite)
//   damper  kd / L [ r u^T P + (u . r) P ] = e (u . r) I - e (u . r) r r^T + e r w^T,
//           e = kd / L, w = u - (u . r) r  (P = I - r r^T; with `damper`, Stiffness::exact, for
//           the springs with kd > 0; u = v_j - v_i)
template <class O>
struct PairBlock {
  using T = typename O::T;
  T a, b, e, w[3];
  PairBlock(const SpringGeometry<O>& g, T k, T kd, T l0, const T* u, bool clamp, bool damper) {
    const T zero = O::like(0.0);
    T t = O::like(1.0) - l0 * g.inv_L;
    if (clamp) t = O::select(O::less(t, zero), zero, t);
    a = k * t;
    b = k * (O::like(1.0) - t);
    e = zero;
    for (int c = 0; c < 3; ++c) w[c] = zero;
    if (!damper) return;
    const auto damped = O::less(zero, kd);
    const T ed = kd * g.inv_L;
    const T ur = dot3<O>(u, g.r);
    for (int c = 0; c < 3; ++c) w[c] = O::select(damped, u[c] - ur * g.r[c], zero);
    e = O::select(damped, ed, zero);
    a = O::select(damped, a + ed * ur, a);
    b = O::select(damped, b - ed * ur, b);
  }
  // B column-major into out[9] (9 registers, or 9 doubles for a scalar).
  void write(const SpringGeometry<O>& g, T* out) const {
    for (int c = 0; c < 3; ++c) {
      // b (r_r r_c): exactly symmetric.
      for (int r = 0; r < 3; ++r) {
        const T diagonal = r == c ? a : O::like(0.0);
        out[3 * c + r] = b * (g.r[r] * g.r[c]) + diagonal;
      }
    }
  }
  // The damper's e r w^T added to write()'s B (only where `damper`).
  void add_damper(const SpringGeometry<O>& g, T* out) const {
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r < 3; ++r) {
        const T term = out[3 * c + r] + e * g.r[r] * w[c];
        out[3 * c + r] = O::select(O::equal(e, O::like(0.0)), out[3 * c + r], term);
      }
    }
  }
  // B q into out[3].
  void apply(const SpringGeometry<O>& g, const T* q, bool damper, T* out) const {
    T rq = b * dot3<O>(g.r, q);
    if (damper) rq = O::select(O::equal(e, O::like(0.0)), rq, rq + e * dot3<O>(w, q));
    for (int c = 0; c < 3; ++c) out[c] = a * q[c] + rq * g.r[c];
  }
};

// Spring s's (ScalarOps) or springs s .. s + kLanes - 1's (LaneOps) force on i into f[0 .. 2].
template <class O, class T = typename O::T>
[[gnu::always_inline]] inline void force_of(const spring_kernels::Springs& sp, const double* x,
                                            const double* v, std::size_t s, T* f) {
  T d[3], u[3];
  difference<O>(x, sp.i + s, sp.j + s, d);
  difference<O>(v, sp.i + s, sp.j + s, u);
  const SpringGeometry<O> g(d);
  const T c = O::load(sp.k + s) * (g.L - O::load(sp.l0 + s)) + O::load(sp.kd + s) * dot3<O>(u, g.r);
  for (int q = 0; q < 3; ++q) f[q] = c * g.r[q];
}

// The same for K_ij (p_j - p_i).
template <class O, class T = typename O::T>
[[gnu::always_inline]] inline void product_of(const spring_kernels::Springs& sp, const double* x,
                                              const double* v, const double* p, bool clamp,
                                              bool damper, std::size_t s, T* Bq) {
  T d[3], q[3], u[3] = {};
  difference<O>(x, sp.i + s, sp.j + s, d);
  difference<O>(p, sp.i + s, sp.j + s, q);
  if (damper) difference<O>(v, sp.i + s, sp.j + s, u);
  const SpringGeometry<O> g(d);
  const PairBlock<O> B(g, O::load(sp.k + s), O::load(sp.kd + s), O::load(sp.l0 + s), u, clamp,
                       damper);
  B.apply(g, q, damper, Bq);
}

// The K_ij block (K != nullptr) and D_ij = kd r r^T block (D != nullptr) of spring s (or
// springs s ..), entry q of the column-major block at K[q * kChunk], D[q * kChunk].
template <class O>
void blocks_of(const spring_kernels::Springs& sp, const double* x, const double* v, bool clamp,
               bool damper, std::size_t s, double* K, double* D) {
  using T = typename O::T;
  constexpr std::size_t stride = spring_kernels::kChunk;
  T d[3], u[3] = {};
  difference<O>(x, sp.i + s, sp.j + s, d);
  if (damper) difference<O>(v, sp.i + s, sp.j + s, u);
  const SpringGeometry<O> g(d);
  T B[9];
  if (K != nullptr) {
    const PairBlock<O> P(g, O::load(sp.k + s), O::load(sp.kd + s), O::load(sp.l0 + s), u, clamp,
                         damper);
    P.write(g, B);
    if (damper) P.add_damper(g, B);
    for (int q = 0; q < 9; ++q) O::store(B[q], K + q * stride);
  }
  if (D != nullptr) {
    const T kd = O::load(sp.kd + s);
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) O::store(kd * (g.r[r] * g.r[c]), D + (3 * c + r) * stride);
  }
}

// Springs [begin, end) through `lane` kLanes at a time, the rest through `single` one by one.
template <class Lane, class Single>
void over_chunk(std::size_t begin, std::size_t end, const Lane& lane, const Single& single) {
  std::size_t s = begin;
  for (; s + LaneOps::kLanes <= end; s += LaneOps::kLanes) lane(s);
  for (; s < end; ++s) single(s);
}

// A chunk kernel's results, spring s's at out + kResult (s - begin) (Stored) or added to its
// particles (Accumulated), one spring (ScalarOps) or kLanes springs (LaneOps) at a time.
struct Stored {
  double* out;
  std::size_t begin;
  template <class O, class T = typename O::T>
  void put(const spring_kernels::Springs&, std::size_t s, const T* r) const {
    O::store3(r, out + spring_kernels::kResult * (s - begin));
  }
};
struct Accumulated {
  double* f;
  template <class O, class T = typename O::T>
  void put(const spring_kernels::Springs& sp, std::size_t s, const T* r) const {
    O::accumulate3(r, sp.i + s, sp.j + s, f);
  }
};

template <class Sink>
void force_springs(const spring_kernels::Springs& sp, const double* x, const double* v,
                   std::size_t begin, std::size_t end, const Sink& sink) {
  over_chunk(
      begin, end,
      [&](std::size_t s) {
        LaneOps::T r[3];
        force_of<LaneOps>(sp, x, v, s, r);
        sink.template put<LaneOps>(sp, s, r);
      },
      [&](std::size_t s) {
        double r[3];
        force_of<ScalarOps>(sp, x, v, s, r);
        sink.template put<ScalarOps>(sp, s, r);
      });
}

template <class Sink>
void product_springs(const spring_kernels::Springs& sp, const double* x, const double* v,
                     const double* p, bool clamp, bool damper, std::size_t begin, std::size_t end,
                     const Sink& sink) {
  over_chunk(
      begin, end,
      [&](std::size_t s) {
        LaneOps::T r[3];
        product_of<LaneOps>(sp, x, v, p, clamp, damper, s, r);
        sink.template put<LaneOps>(sp, s, r);
      },
      [&](std::size_t s) {
        double r[3];
        product_of<ScalarOps>(sp, x, v, p, clamp, damper, s, r);
        sink.template put<ScalarOps>(sp, s, r);
      });
}

void force_chunk(const spring_kernels::Springs& sp, const double* x, const double* v,
                 std::size_t begin, std::size_t end, double* out) {
  force_springs(sp, x, v, begin, end, Stored{out, begin});
}

void force_accumulate(const spring_kernels::Springs& sp, const double* x, const double* v,
                      std::size_t begin, std::size_t end, double* f) {
  force_springs(sp, x, v, begin, end, Accumulated{f});
}

void product_chunk(const spring_kernels::Springs& sp, const double* x, const double* v,
                   const double* p, bool clamp, bool damper, std::size_t begin, std::size_t end,
                   double* out) {
  product_springs(sp, x, v, p, clamp, damper, begin, end, Stored{out, begin});
}

void product_accumulate(const spring_kernels::Springs& sp, const double* x, const double* v,
                        const double* p, bool clamp, bool damper, std::size_t begin,
                        std::size_t end, double* out) {
  product_springs(sp, x, v, p, clamp, damper, begin, end, Accumulated{out});
}

void blocks_chunk(const spring_kernels::Springs& sp, const double* x, const double* v,
                  std::size_t begin, std::size_t end, bool clamp, bool damper, double* K,
                  double* D) {
  const auto at = [&](double* a, std::size_t s) { return a == nullptr ? nullptr : a + (s - begin); };
  over_chunk(
      begin, end,
      [&](std::size_t s) { blocks_of<LaneOps>(sp, x, v, clamp, damper, s, at(K, s), at(D, s)); },
      [&](std::size_t s) { blocks_of<ScalarOps>(sp, x, v, clamp, damper, s, at(K, s), at(D, s)); });
}
