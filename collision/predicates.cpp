// The exact stage of the orientation predicates (see predicates.hpp): the determinant as a
// floating-point expansion. An expansion is a sum x_0 + x_1 + ... of doubles sorted by
// increasing magnitude and nonoverlapping (Shewchuk 1997, section 2); its value is exact, and
// its sign is the sign of its last (largest) nonzero component.
//
//   orient3d = det[b - a, c - a, d - a]
//            = bax (cay daz - caz day) + bay (caz dax - cax daz) + baz (cax day - cay dax)
//
// Each difference is exact as a two-component expansion (Two-Diff); each product of two such
// is at most 8 components, each 2x2 minor 16, each scaled minor 64, the sum 192. When every
// difference is exact in one double (nearby coordinates: Sterbenz), the same sums have at
// most 2, 4, 8 and 24 components.
//
// The expansions are exact only while no product underflows or overflows. Every nonzero
// double of magnitude in [2^-250, 2^250] is a multiple of 2^-302, so every difference is, every
// component of a product of two is a nonzero multiple of 2^-604 or zero, and of three of
// 2^-906, all normal numbers; the largest stay below 2^760. Inputs outside that window (or
// not finite) take a big-integer evaluation instead: every coordinate is m 2^e with an
// integer m of 53 bits, so after scaling all by 2^-min(e) the determinant is an integer
// polynomial of at most 6500 bits, evaluated in 32-bit limbs. Non-finite inputs give 0.
//
// This file must be compiled without floating-point contraction (CMake sets
// -ffp-contract=off): a fused multiply-add in Split or Two-Product would break them.
#include "odestudy/collision/predicates.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <initializer_list>

namespace odestudy::predicates_detail {

namespace {

// x + y = a + b exactly, |y| <= ulp(x) / 2.
inline void two_sum(double a, double b, double& x, double& y) {
  x = a + b;
  const double b_virtual = x - a;
  const double a_virtual = x - b_virtual;
  y = (a - a_virtual) + (b - b_virtual);
}

// x + y = a - b exactly.
inline void two_diff(double a, double b, double& x, double& y) {
  x = a - b;
  const double b_virtual = a - x;
  const double a_virtual = x + b_virtual;
  y = (a - a_virtual) + (b_virtual - b);
}

// a = hi + lo with hi, lo of at most 26 significant bits each (Dekker).
inline void split(double a, double& hi, double& lo) {
  constexpr double kSplitter = 134217729.0;  // 2^27 + 1
  const double c = kSplitter * a;
  const double big = c - a;
  hi = c - big;
  lo = a - hi;
}

// x + y = a b exactly (Dekker, Veltkamp).
inline void two_product(double a, double b, double& x, double& y) {
  x = a * b;
  double ahi, alo, bhi, blo;
  split(a, ahi, alo);
  split(b, bhi, blo);
  const double err1 = x - ahi * bhi;
  const double err2 = err1 - alo * bhi;
  const double err3 = err2 - ahi * blo;
  y = alo * blo - err3;
}

// A fixed-capacity expansion: components in increasing magnitude, zeros eliminated.
template <std::size_t N>
struct Expansion {
  std::array<double, N> x{};
  std::size_t n = 0;

  int sign() const { return n == 0 ? 0 : sign_of(x[n - 1]); }
};

// h = e b (Shewchuk's Scale-Expansion with zero elimination).
template <std::size_t N, std::size_t M>
void scale(const Expansion<M>& e, double b, Expansion<N>& h) {
  static_assert(N >= 2 * M);
  h.n = 0;
  if (e.n == 0) return;
  double q, hh;
  two_product(e.x[0], b, q, hh);
  if (hh != 0.0) h.x[h.n++] = hh;
  for (std::size_t i = 1; i < e.n; ++i) {
    double p1, p0, sum;
    two_product(e.x[i], b, p1, p0);
    two_sum(q, p0, sum, hh);
    if (hh != 0.0) h.x[h.n++] = hh;
    two_sum(p1, sum, q, hh);  // Fast-Two-Sum in the paper; Two-Sum is exact without its premise
    if (hh != 0.0) h.x[h.n++] = hh;
  }
  if (q != 0.0 || h.n == 0) h.x[h.n++] = q;
  if (h.n == 1 && h.x[0] == 0.0) h.n = 0;
}

// h = e + f (Shewchuk's Fast-Expansion-Sum with zero elimination): merge the components by
// magnitude, then sweep them with Two-Sum.
template <std::size_t N, std::size_t M, std::size_t K>
void add(const Expansion<M>& e, const Expansion<K>& f, Expansion<N>& h) {
  static_assert(N >= M + K);
  std::array<double, M + K> merged;
  std::size_t i = 0, j = 0, m = 0;
  while (i < e.n && j < f.n) {
    merged[m++] = std::abs(f.x[j]) > std::abs(e.x[i]) ? e.x[i++] : f.x[j++];
  }
  while (i < e.n) merged[m++] = e.x[i++];
  while (j < f.n) merged[m++] = f.x[j++];
  h.n = 0;
  if (m == 0) return;
  double q = merged[0];
  for (std::size_t k = 1; k < m; ++k) {
    double sum, hh;
    two_sum(q, merged[k], sum, hh);
    if (hh != 0.0) h.x[h.n++] = hh;
    q = sum;
  }
  if (q != 0.0 || h.n == 0) h.x[h.n++] = q;
  if (h.n == 1 && h.x[0] == 0.0) h.n = 0;
}

template <std::size_t N>
Expansion<N> negated(Expansion<N> e) {
  for (std::size_t i = 0; i < e.n; ++i) e.x[i] = -e.x[i];
  return e;
}

// The exact difference a - b as an expansion of at most 2 components.
Expansion<2> difference(double a, double b) {
  Expansion<2> e;
  double x, y;
  two_diff(a, b, x, y);
  if (y != 0.0) e.x[e.n++] = y;
  if (x != 0.0) e.x[e.n++] = x;
  return e;
}

// The exact product of two expansions: sum over f's components of e scaled by each.
template <std::size_t N, std::size_t M, std::size_t K>
Expansion<N> product(const Expansion<M>& e, const Expansion<K>& f) {
  static_assert(K <= 2 && N >= 2 * M * K);
  Expansion<N> result;
  if (f.n == 0) return result;
  if (f.n == 1) {
    scale(e, f.x[0], result);
    return result;
  }
  if constexpr (K == 2) {
    Expansion<2 * M> first, second;
    scale(e, f.x[0], first);
    scale(e, f.x[1], second);
    add(first, second, result);
  }
  return result;
}

// u v - w z for exact differences u, v, w, z (each at most D components): at most 4 D^2.
template <std::size_t D>
Expansion<4 * D * D> minor2(const Expansion<D>& u, const Expansion<D>& v, const Expansion<D>& w,
                            const Expansion<D>& z) {
  const Expansion<2 * D* D> uv = product<2 * D * D>(u, v);
  const Expansion<2 * D* D> wz = product<2 * D * D>(w, z);
  Expansion<4 * D * D> result;
  add(uv, negated(wz), result);
  return result;
}

// bax (cay daz - caz day) + bay (caz dax - cax daz) + baz (cax day - cay dax) for the nine
// exact differences d = (bax, bay, baz, cax, cay, caz, dax, day, daz) of at most D components.
template <std::size_t D>
int orient3d_of_differences(const std::array<Expansion<D>, 9>& d) {
  constexpr std::size_t kTerm = 8 * D * D * D;
  const auto term = [&](int outer, int u, int v, int w, int z) {
    return product<kTerm>(minor2(d[u], d[v], d[w], d[z]), d[outer]);
  };
  const Expansion<kTerm> t1 = term(0, 4, 8, 5, 7), t2 = term(1, 5, 6, 3, 8),
                         t3 = term(2, 3, 7, 4, 6);
  Expansion<2 * kTerm> t12;
  add(t1, t2, t12);
  Expansion<3 * kTerm> det;
  add(t12, t3, det);
  return det.sign();
}

// ---- the big-integer fallback -------------------------------------------------------------

// A signed integer of at most kLimbs 32-bit limbs (little-endian), on the stack.
class BigInt {
 public:
  static constexpr int kLimbs = 212;  // 6784 bits: three factors of 2152 bits, and a sum

  // |m| 2^shift with the sign of m (|m| < 2^53, 0 <= shift < 2100).
  static BigInt scaled(std::int64_t m, int shift) {
    BigInt r;
    if (m == 0) return r;
    r.sign_ = m < 0 ? -1 : 1;
    std::uint64_t magnitude =
        m < 0 ? static_cast<std::uint64_t>(-m) : static_cast<std::uint64_t>(m);
    const int word = shift / 32, bit = shift % 32;
    // magnitude 2^bit < 2^85 spans at most three limbs.
    const std::uint64_t low = magnitude << bit, high = bit == 0 ? 0 : magnitude >> (64 - bit);
    r.limb_[word] = static_cast<std::uint32_t>(low);
    r.limb_[word + 1] = static_cast<std::uint32_t>(low >> 32);
    r.limb_[word + 2] = static_cast<std::uint32_t>(high);
    r.size_ = word + 3;
    r.trim();
    return r;
  }

  int sign() const { return sign_; }
  BigInt operator-() const {
    BigInt r = *this;
    r.sign_ = -r.sign_;
    return r;
  }
  friend BigInt operator+(const BigInt& a, const BigInt& b) {
    if (a.sign_ == 0) return b;
    if (b.sign_ == 0) return a;
    if (a.sign_ == b.sign_) {
      BigInt r = add_magnitudes(a, b);
      r.sign_ = a.sign_;
      return r;
    }
    const int c = compare_magnitudes(a, b);
    if (c == 0) return BigInt();
    BigInt r = c > 0 ? subtract_magnitudes(a, b) : subtract_magnitudes(b, a);
    r.sign_ = c > 0 ? a.sign_ : b.sign_;
    return r;
  }
  friend BigInt operator-(const BigInt& a, const BigInt& b) { return a + (-b); }
  friend BigInt operator*(const BigInt& a, const BigInt& b) {
    BigInt r;
    if (a.sign_ == 0 || b.sign_ == 0) return r;
    for (int i = 0; i < a.size_; ++i) {
      std::uint64_t carry = 0;
      for (int j = 0; j < b.size_; ++j) {
        const std::uint64_t t =
            static_cast<std::uint64_t>(a.limb_[i]) * b.limb_[j] + r.limb_[i + j] + carry;
        r.limb_[i + j] = static_cast<std::uint32_t>(t);
        carry = t >> 32;
      }
      r.limb_[i + b.size_] = static_cast<std::uint32_t>(carry);
    }
    r.size_ = a.size_ + b.size_;
    r.sign_ = a.sign_ * b.sign_;
    r.trim();
    return r;
  }

 private:
  void trim() {
    while (size_ > 0 && limb_[size_ - 1] == 0) --size_;
    if (size_ == 0) sign_ = 0;
  }
  static int compare_magnitudes(const BigInt& a, const BigInt& b) {
    if (a.size_ != b.size_) return a.size_ < b.size_ ? -1 : 1;
    for (int k = a.size_ - 1; k >= 0; --k) {
      if (a.limb_[k] != b.limb_[k]) return a.limb_[k] < b.limb_[k] ? -1 : 1;
    }
    return 0;
  }
  static BigInt add_magnitudes(const BigInt& a, const BigInt& b) {
    BigInt r;
    const int n = std::max(a.size_, b.size_);
    std::uint64_t carry = 0;
    for (int k = 0; k < n; ++k) {
      const std::uint64_t t = static_cast<std::uint64_t>(a.limb_[k]) + b.limb_[k] + carry;
      r.limb_[k] = static_cast<std::uint32_t>(t);
      carry = t >> 32;
    }
    r.limb_[n] = static_cast<std::uint32_t>(carry);
    r.size_ = n + 1;
    r.sign_ = 1;
    r.trim();
    return r;
  }
  // |a| - |b| for |a| > |b|.
  static BigInt subtract_magnitudes(const BigInt& a, const BigInt& b) {
    BigInt r;
    std::int64_t borrow = 0;
    for (int k = 0; k < a.size_; ++k) {
      std::int64_t t = static_cast<std::int64_t>(a.limb_[k]) - b.limb_[k] - borrow;
      borrow = t < 0;
      if (t < 0) t += std::int64_t{1} << 32;
      r.limb_[k] = static_cast<std::uint32_t>(t);
    }
    r.size_ = a.size_;
    r.sign_ = 1;
    r.trim();
    return r;
  }

  std::array<std::uint32_t, kLimbs + 1> limb_{};  // one spare limb for carries
  int size_ = 0;
  int sign_ = 0;
};

// Whether every coordinate is zero or of magnitude in [2^-250, 2^250] (see the file comment).
bool in_expansion_range(std::initializer_list<double> values) {
  for (double v : values) {
    const double m = std::abs(v);
    if (m != 0.0 && !(m >= 0x1p-250 && m <= 0x1p250)) return false;
  }
  return true;
}

// The coordinates as big integers, all scaled by one power of two; false if one is not finite.
template <std::size_t N>
bool to_integers(const std::array<double, N>& x, std::array<BigInt, N>& out) {
  std::array<std::int64_t, N> mantissa{};
  std::array<int, N> exponent{};
  int lowest = 0;
  bool any = false;
  for (std::size_t k = 0; k < N; ++k) {
    if (!std::isfinite(x[k])) return false;
    if (x[k] == 0.0) continue;
    int e;
    const double f = std::frexp(x[k], &e);  // x = f 2^e, 0.5 <= |f| < 1
    mantissa[k] = static_cast<std::int64_t>(std::ldexp(f, 53));
    exponent[k] = e - 53;
    lowest = any ? std::min(lowest, exponent[k]) : exponent[k];
    any = true;
  }
  for (std::size_t k = 0; k < N; ++k) out[k] = BigInt::scaled(mantissa[k], exponent[k] - lowest);
  return true;
}

int orient3d_big(const double* a, const double* b, const double* c, const double* d) {
  std::array<BigInt, 12> v;
  if (!to_integers(std::array<double, 12>{a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2],
                                          d[0], d[1], d[2]},
                   v)) {
    return 0;
  }
  const BigInt bax = v[3] - v[0], bay = v[4] - v[1], baz = v[5] - v[2];
  const BigInt cax = v[6] - v[0], cay = v[7] - v[1], caz = v[8] - v[2];
  const BigInt dax = v[9] - v[0], day = v[10] - v[1], daz = v[11] - v[2];
  return (bax * (cay * daz - caz * day) + bay * (caz * dax - cax * daz) +
          baz * (cax * day - cay * dax))
      .sign();
}

int orient2d_big(double ax, double ay, double bx, double by, double cx, double cy) {
  std::array<BigInt, 6> v;
  if (!to_integers(std::array<double, 6>{ax, ay, bx, by, cx, cy}, v)) return 0;
  return ((v[2] - v[0]) * (v[5] - v[1]) - (v[3] - v[1]) * (v[4] - v[0])).sign();
}

}  // namespace

int orient3d_exact(const double* a, const double* b, const double* c, const double* d_point) {
  if (!in_expansion_range({a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2], d_point[0],
                           d_point[1], d_point[2]})) {
    return orient3d_big(a, b, c, d_point);
  }
  std::array<Expansion<2>, 9> d;
  bool single = true;  // every difference exact in one double (common: nearby coordinates)
  for (int k = 0; k < 3; ++k) {
    d[k] = difference(b[k], a[k]);
    d[3 + k] = difference(c[k], a[k]);
    d[6 + k] = difference(d_point[k], a[k]);
  }
  for (const Expansion<2>& e : d) single = single && e.n <= 1;
  if (single) {
    // At most 24 components instead of 192.
    std::array<Expansion<1>, 9> d1;
    for (int k = 0; k < 9; ++k) {
      d1[k].n = d[k].n;
      d1[k].x[0] = d[k].n == 1 ? d[k].x[0] : 0.0;
    }
    return orient3d_of_differences(d1);
  }
  return orient3d_of_differences(d);
}

int orient2d_exact(double ax, double ay, double bx, double by, double cx, double cy) {
  if (!in_expansion_range({ax, ay, bx, by, cx, cy})) return orient2d_big(ax, ay, bx, by, cx, cy);
  // (bx - ax)(cy - ay) - (by - ay)(cx - ax)
  const Expansion<16> det =
      minor2(difference(bx, ax), difference(cy, ay), difference(by, ay), difference(cx, ax));
  return det.sign();
}

}  // namespace odestudy::predicates_detail
