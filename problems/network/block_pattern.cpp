#include "odestudy/problems/network/block_pattern.hpp"

#include <algorithm>

namespace odestudy {

BlockPattern::BlockPattern(Eigen::Index particles,
                           const std::vector<std::pair<Eigen::Index, Eigen::Index>>& pairs) {
  const Eigen::Index n = 3 * particles;
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(9 * (static_cast<std::size_t>(particles) + 2 * pairs.size()));
  auto add_block = [&](Eigen::Index a, Eigen::Index b) {
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) entries.emplace_back(3 * a + r, 3 * b + c, 1.0);
  };
  for (Eigen::Index p = 0; p < particles; ++p) add_block(p, p);
  for (const auto& [i, j] : pairs) {
    add_block(i, j);
    add_block(j, i);
  }
  pattern_.resize(n, n);
  pattern_.setFromTriplets(entries.begin(), entries.end());
  pattern_.makeCompressed();
  pattern_.coeffs().setZero();

  diagonal_.reserve(static_cast<std::size_t>(particles));
  for (Eigen::Index p = 0; p < particles; ++p) diagonal_.push_back(block_offsets(p, p));
  pairs_.reserve(pairs.size());
  for (const auto& [i, j] : pairs)
    pairs_.push_back(
        {block_offsets(i, i), block_offsets(i, j), block_offsets(j, i), block_offsets(j, j)});
  // Two springs joining the same particles (either way round) share their blocks.
  std::vector<int> tops;
  tops.reserve(2 * pairs_.size());
  for (const Offsets& o : pairs_) {
    tops.push_back(o.ij[0]);
    tops.push_back(o.ji[0]);
  }
  std::sort(tops.begin(), tops.end());
  distinct_pairs_ = std::adjacent_find(tops.begin(), tops.end()) == tops.end();
  if (!distinct_pairs_) return;  // set_columns() is not called
  // Every column of particle p holds its diagonal block and one block per pair of p.
  const auto count = static_cast<std::size_t>(particles);
  column_begin_.assign(count + 1, 0);
  for (std::size_t p = 0; p < count; ++p) column_begin_[p + 1] = 1;
  for (const auto& [i, j] : pairs) {
    ++column_begin_[static_cast<std::size_t>(i) + 1];
    ++column_begin_[static_cast<std::size_t>(j) + 1];
  }
  for (std::size_t p = 0; p < count; ++p) column_begin_[p + 1] += column_begin_[p];
  columns_.resize(column_begin_[count]);
  std::vector<std::size_t> next(column_begin_.begin(), column_begin_.end() - 1);
  for (std::size_t p = 0; p < count; ++p)
    columns_[next[p]++] = {kDiagonal, static_cast<std::int32_t>(p)};
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const auto [i, j] = pairs[k];
    const auto pair = static_cast<std::uint32_t>(2 * k);
    columns_[next[static_cast<std::size_t>(i)]++] = {pair, static_cast<std::int32_t>(j)};
    columns_[next[static_cast<std::size_t>(j)]++] = {pair + 1, static_cast<std::int32_t>(i)};
  }
  for (std::size_t p = 0; p < count; ++p)
    std::sort(columns_.begin() + static_cast<std::ptrdiff_t>(column_begin_[p]),
              columns_.begin() + static_cast<std::ptrdiff_t>(column_begin_[p + 1]),
              [](const ColumnBlock& a, const ColumnBlock& b) { return a.row < b.row; });
}

bool BlockPattern::begin_refill(SpMat& m) const {
  // The row indices are checked by the refill itself (the header).
  if (distinct_pairs_ && m.rows() == pattern_.rows() && m.cols() == pattern_.cols() &&
      m.isCompressed() && m.nonZeros() == pattern_.nonZeros() &&
      std::equal(pattern_.outerIndexPtr(), pattern_.outerIndexPtr() + pattern_.outerSize() + 1,
                 m.outerIndexPtr()))
    return true;
  reset(m);
  return false;
}

std::array<int, 3> BlockPattern::block_offsets(Eigen::Index row_particle,
                                               Eigen::Index col_particle) const {
  std::array<int, 3> offsets{};
  const int* outer = pattern_.outerIndexPtr();
  const int* inner = pattern_.innerIndexPtr();
  for (int c = 0; c < 3; ++c) {
    const Eigen::Index col = 3 * col_particle + c;
    const int* begin = inner + outer[col];
    const int* end = inner + outer[col + 1];
    const int* top = std::lower_bound(begin, end, static_cast<int>(3 * row_particle));
    offsets[static_cast<std::size_t>(c)] = static_cast<int>(top - inner);
  }
  return offsets;
}

bool BlockPattern::holds_pattern(const SpMat& m) const {
  if (m.rows() != pattern_.rows() || m.cols() != pattern_.cols() || !m.isCompressed() ||
      m.nonZeros() != pattern_.nonZeros())
    return false;
  const auto outer = pattern_.outerSize() + 1;
  return std::equal(pattern_.outerIndexPtr(), pattern_.outerIndexPtr() + outer,
                    m.outerIndexPtr()) &&
         std::equal(pattern_.innerIndexPtr(), pattern_.innerIndexPtr() + pattern_.nonZeros(),
                    m.innerIndexPtr());
}

void BlockPattern::reset(SpMat& m) const {
  if (holds_pattern(m)) {
    m.coeffs().setZero();
  } else {
    m = pattern_;
  }
}

}  // namespace odestudy
