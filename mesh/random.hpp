// SplitMix64 (G. Steele, D. Lea, C. Flood, "Fast splittable pseudorandom number generators",
// OOPSLA 2014; S. Vigna's public-domain reference code): the state advances by the golden
// gamma 0x9E3779B97F4A7C15 and each output is the state through a fixed bijective mixer.
//   z = (s += gamma); z = (z ^ z >> 30) * 0xBF58476D1CE4E5B9; z = (z ^ z >> 27) *
//   0x94D049BB133111EB; return z ^ z >> 31
// Its k-th output is a pure function of (seed, k), so any point of a stream can be drawn
// directly (at(k)) and the mesher's points do not depend on the order it visits them in.
// The project's own generator rather than std::'s distributions, whose algorithms are
// implementation-defined: the same seed gives the same mesh, bit for bit, everywhere.
#pragma once

#include <cstdint>

namespace odestudy::mesh {

class SplitMix64 {
 public:
  static constexpr std::uint64_t gamma = 0x9E3779B97F4A7C15ULL;

  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}

  std::uint64_t next() {
    state_ += gamma;
    return mix(state_);
  }
  // The k-th output (k = 0, 1, ...) of the stream seeded with `seed`.
  static std::uint64_t at(std::uint64_t seed, std::uint64_t k) {
    return mix(seed + (k + 1) * gamma);
  }

  // A double uniform in [0, 1): the top 53 bits over 2^53.
  static double unit(std::uint64_t x) { return static_cast<double>(x >> 11) * 0x1.0p-53; }

  static std::uint64_t mix(std::uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }

 private:
  std::uint64_t state_;
};

}  // namespace odestudy::mesh
