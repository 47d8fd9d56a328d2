// The sparsity pattern of a particle system's 3N x 3N stiffness K (and damping D): a dense
// 3x3 block on the diagonal for every particle and a pair of blocks (i, j), (j, i) for every
// spring. The pattern is built once; each block's offsets into the value array are recorded
// with it, so a matrix that already holds the pattern is refilled in place: no search, no
// setFromTriplets, no allocation.
//
// A spring (i, j) with K_ij = B adds the notes' four blocks
//   K_ii += -B,  K_ij += B,  K_ji += B,  K_jj += -B
// (translation invariance: every block row sums to zero).
#pragma once

#include <array>
#include <utility>
#include <vector>

#include "odestudy/problems/problem.hpp"
#include "odestudy/problems/spring.hpp"

namespace odestudy {

class BlockPattern {
 public:
  BlockPattern() = default;
  // `pairs` are the springs' particle pairs, in the order add_pair() refers to them.
  BlockPattern(Eigen::Index particles,
               const std::vector<std::pair<Eigen::Index, Eigen::Index>>& pairs);

  const SpMat& pattern() const { return pattern_; }
  // Does m hold exactly this pattern (compressed, same index arrays)?
  bool holds_pattern(const SpMat& m) const;
  // Gives m this pattern with zero values: in place if it holds it already, else by a copy.
  void reset(SpMat& m) const;

  // The pair's four blocks from B = K_ij.
  void add_pair(SpMat& m, std::size_t pair, const Mat3& B) const {
    double* values = m.valuePtr();
    const Offsets& o = pairs_[pair];
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r < 3; ++r) {
        values[o.ii[c] + r] -= B(r, c);
        values[o.ij[c] + r] += B(r, c);
        values[o.ji[c] + r] += B(r, c);
        values[o.jj[c] + r] -= B(r, c);
      }
    }
  }
  // Prepares m (as reset()) for a refill that writes every pair's blocks: when no two pairs
  // share a block and m holds the pattern, m is left as it is and the refill overwrites every
  // value (returns true); else m is zeroed and the pairs' blocks are added (false).
  bool begin_refill(SpMat& m) const;
  // Pair `pair`'s block in particle p's block column, (j, i) for p = i and (i, j) for p = j
  // (j_side): = B with `set`, else += B; B column-major.
  void add_column_block(SpMat& m, std::size_t pair, bool j_side, const double* B, bool set) const {
    double* values = m.valuePtr();
    const Offsets& o = pairs_[pair];
    const std::array<int, 3>& off = j_side ? o.ij : o.ji;
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r < 3; ++r) {
        if (set) {
          values[off[c] + r] = B[3 * c + r];
        } else {
          values[off[c] + r] += B[3 * c + r];
        }
      }
    }
  }
  // Overwrites the diagonal block of particle p; B column-major.
  void set_diagonal(SpMat& m, Eigen::Index p, const double* B) const {
    double* values = m.valuePtr();
    const std::array<int, 3>& o = diagonal_[static_cast<std::size_t>(p)];
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) values[o[c] + r] = B[3 * c + r];
  }
  // The diagonal block of particle p.
  void add_diagonal(SpMat& m, Eigen::Index p, const Mat3& B) const {
    double* values = m.valuePtr();
    const std::array<int, 3>& o = diagonal_[static_cast<std::size_t>(p)];
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) values[o[c] + r] += B(r, c);
  }

 private:
  // Value offset of each block's top entry in its three columns (the three rows of a block
  // are consecutive within a column).
  struct Offsets {
    std::array<int, 3> ii, ij, ji, jj;
  };
  std::array<int, 3> block_offsets(Eigen::Index row_particle, Eigen::Index col_particle) const;

  SpMat pattern_;
  std::vector<std::array<int, 3>> diagonal_;
  std::vector<Offsets> pairs_;
  bool distinct_pairs_ = true;  // no two pairs share a block
};

}  // namespace odestudy
