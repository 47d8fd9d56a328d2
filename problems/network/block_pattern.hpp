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
#include <cstdint>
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
  // Prepares m for a refill that writes every pair's blocks and every diagonal block once.
  // When no two pairs share a block and m has the pattern's size, number of nonzeros and column
  // starts (compressed), m is left as it is, the refill overwrites every value (returns true)
  // and checks, entry by entry as it writes, that m's row index is the pattern's; a refill
  // whose check fails must reset(m) and start again (m has another pattern with as many
  // nonzeros a column). Else m is reset() and the pairs' blocks are added (false). So m's index
  // arrays are read once, in the pass that writes its values, and the pattern's own not at all.
  bool begin_refill(SpMat& m) const;
  // Pair `pair`'s block in particle p's block column, (j, i) for p = i and (i, j) for p = j
  // (j_side): += B, B column-major, entry q at B[q * stride]. (A refill sets whole columns
  // with set_columns.)
  void add_column_block(SpMat& m, std::size_t pair, bool j_side, const double* B,
                        std::size_t stride) const {
    double* values = m.valuePtr();
    const Offsets& o = pairs_[pair];
    const std::array<int, 3>& off = j_side ? o.ij : o.ji;
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r)
        values[off[c] + r] += B[static_cast<std::size_t>(3 * c + r) * stride];
  }
  // After a begin_refill() that returned true: overwrites particle p's three columns front to
  // back, block by block in row order, the diagonal block from `diagonal` (column-major) and
  // pair `pair`'s block in p's column (see add_column_block) from block(pair, j_side), which
  // gives its column-major entry q at [q * stride]; returns whether m's row indices there are
  // the pattern's. Writing each column in order keeps the stores to consecutive addresses.
  template <class Block>
  bool set_columns(SpMat& m, Eigen::Index p, const double* diagonal, std::size_t stride,
                   const Block& block) const {
    double* values = m.valuePtr();
    const int* rows = m.innerIndexPtr();
    const int* outer = m.outerIndexPtr() + 3 * p;
    const auto pp = static_cast<std::size_t>(p);
    int differ = 0;  // the rows' differences or-ed, no chain of comparisons
    for (std::size_t e = column_begin_[pp]; e < column_begin_[pp + 1]; ++e) {
      const ColumnBlock& b = columns_[e];
      const bool is_diagonal = b.pair == kDiagonal;
      const double* B = is_diagonal ? diagonal : block(b.pair >> 1, (b.pair & 1U) != 0);
      const std::size_t step = is_diagonal ? 1 : stride;
      const int top = 3 * b.row;
      const int k = 3 * static_cast<int>(e - column_begin_[pp]);
      for (int c = 0; c < 3; ++c) {
        const int o = outer[c] + k;
        for (int r = 0; r < 3; ++r) values[o + r] = B[static_cast<std::size_t>(3 * c + r) * step];
        differ |= (rows[o] ^ top) | (rows[o + 1] ^ (top + 1)) | (rows[o + 2] ^ (top + 2));
      }
    }
    return differ == 0;
  }
  // Overwrites the diagonal block of particle p (B column-major).
  void set_diagonal(SpMat& m, Eigen::Index p, const double* B) const {
    const std::array<int, 3>& off = diagonal_[static_cast<std::size_t>(p)];
    double* values = m.valuePtr();
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) values[off[c] + r] = B[3 * c + r];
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
  // The blocks of particle p's columns in row order: columns_[column_begin_[p] ..
  // column_begin_[p + 1]), each 2 pair + (p is the pair's second particle), or kDiagonal, with
  // its row particle.
  static constexpr std::uint32_t kDiagonal = ~std::uint32_t{0};
  struct ColumnBlock {
    std::uint32_t pair;
    std::int32_t row;
  };
  std::vector<std::size_t> column_begin_;
  std::vector<ColumnBlock> columns_;

  SpMat pattern_;
  std::vector<std::array<int, 3>> diagonal_;
  std::vector<Offsets> pairs_;
  bool distinct_pairs_ = true;  // no two pairs share a block
};

}  // namespace odestudy
