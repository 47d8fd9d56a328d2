#include "odestudy/integrators/multigrid.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>

namespace odestudy {

namespace {

// Positions within this fraction of a lattice spacing of a lattice plane are taken to lie on
// it (the flat grid's particles on the coarse lattice, up to the round-off of their
// coordinates), so that they get one weight instead of a second one of 1e-16.
constexpr double kSnap = 1e-9;

// The value offset of entry (row, col) in the compressed column-major m, -1 when not stored.
int stored_offset(const SpMat& m, Eigen::Index row, Eigen::Index col) {
  const int* inner = m.innerIndexPtr();
  const int* begin = inner + m.outerIndexPtr()[col];
  const int* end = inner + m.outerIndexPtr()[col + 1];
  const int* it = std::lower_bound(begin, end, static_cast<int>(row));
  return it != end && *it == row ? static_cast<int>(it - inner) : -1;
}

// Components per node: 3 for a particle network, 1 for a system whose DOFs are not triples.
Eigen::Index block_size(Eigen::Index dofs) {
  return dofs % 3 == 0 ? 3 : 1;
}

}  // namespace

int spanned_dimensions(CRef positions) {
  const Eigen::Index particles = positions.size() / 3;
  if (particles == 0) return 0;
  const auto xyz = positions.head(3 * particles).reshaped(3, particles);
  const Eigen::Vector3d extent = xyz.rowwise().maxCoeff() - xyz.rowwise().minCoeff();
  int spanned = 0;
  for (int k = 0; k < 3; ++k) spanned += spans_direction(extent[k], extent.maxCoeff()) ? 1 : 0;
  return spanned;
}

void GeometricMultigrid::build(CRef positions, const SpMat& A, CRef free, int sweeps,
                               Eigen::Index coarsest_dofs) {
  levels_.clear();
  // At least one sweep: the presmoothing always runs one forward sweep, and the V-cycle is
  // symmetric only with as many backward sweeps after it.
  sweeps_ = std::max(1, sweeps);
  fine_ = &A;
  Level fine;
  fine.n = A.rows();
  fine.x = positions;
  levels_.push_back(std::move(fine));
  while (levels_.back().n > coarsest_dofs) {
    const Eigen::Index before = levels_.back().n;
    // Below the fine level every DOF is free (the fixed ones have no coarse counterpart) except
    // those with an empty column of P (identity rows): the next P must not interpolate them.
    Vec coarse_free = Vec::Ones(before);
    for (int J : levels_.back().empty) coarse_free[J] = 0.0;
    coarsen(levels_.size() - 1, levels_.size() == 1 ? free : CRef(coarse_free));
    const Eigen::Index after = levels_.back().n;
    if (after == 0 || after > before * 9 / 10) {  // nothing free, or no longer shrinking
      levels_.pop_back();
      levels_.back().P = levels_.back().Pt = levels_.back().T = Rows{};
      break;
    }
    galerkin_pattern(levels_.size() - 2);
  }
  Eigen::Index widest = 0;
  for (Level& l : levels_) {
    for (Vec* v : {&l.r, &l.b, &l.z}) v->setZero(l.n);
    widest = std::max(widest, l.n);
    // The 3x3 (or 1x1) diagonal blocks' offsets.
    const SpMat& m = matrix(l);
    const Eigen::Index bs = block_size(l.n);
    l.diagonal_blocks.clear();
    for (Eigen::Index p = 0; p < l.n / bs; ++p)
      for (Eigen::Index a = 0; a < bs; ++a)
        for (Eigen::Index c = 0; c < bs; ++c)
          l.diagonal_blocks.push_back(stored_offset(m, bs * p + a, bs * p + c));
    l.block_inverse.assign(l.diagonal_blocks.size(), 0.0);
    // Do each node's 3 columns (rows) have the same pattern?
    l.blocked = bs == 3;
    const int* inner = m.innerIndexPtr();
    const int* outer = m.outerIndexPtr();
    for (Eigen::Index p = 0; l.blocked && p < l.n / 3; ++p) {
      const int length = outer[3 * p + 1] - outer[3 * p];
      for (Eigen::Index c = 1; c < 3; ++c)
        l.blocked =
            l.blocked && outer[3 * p + c + 1] - outer[3 * p + c] == length &&
            std::equal(inner + outer[3 * p], inner + outer[3 * p + 1], inner + outer[3 * p + c]);
    }
    l.split.clear();
    for (Eigen::Index p = 0; l.blocked && p < l.n / 3; ++p)
      l.split.push_back(
          static_cast<int>(std::lower_bound(inner + outer[3 * p], inner + outer[3 * p + 1],
                                            static_cast<int>(3 * p)) -
                           inner));
  }
  accumulator_.assign(static_cast<std::size_t>(widest), 0.0);
  coarsest_.analyze(levels_.size() == 1 ? A : levels_.back().A);
}

void GeometricMultigrid::coarsen(std::size_t from, CRef free) {
  const Vec& x = levels_[from].x;
  const Eigen::Index n = levels_[from].n;
  const Eigen::Index bs = block_size(n);
  const Eigen::Index nodes = n / bs;
  const Eigen::Index dims = bs == 3 ? 3 : 1;
  auto coordinate = [&](Eigen::Index node, Eigen::Index k) {
    return bs == 3 ? x[3 * node + k] : x[node];
  };
  // The lattice: the origin is the fine level's box corner, the spacing twice the fine one's,
  // doubled again at every level (the coarse nodes lie on the lattice of the level before).
  std::array<double, 3> lo{}, hi{};
  lo.fill(INFINITY);
  hi.fill(-INFINITY);
  for (Eigen::Index p = 0; p < nodes; ++p)
    for (Eigen::Index k = 0; k < dims; ++k) {
      lo[k] = std::min(lo[k], coordinate(p, k));
      hi[k] = std::max(hi[k], coordinate(p, k));
    }
  if (from == 0) {
    double largest = 0.0;
    for (Eigen::Index k = 0; k < dims; ++k) largest = std::max(largest, hi[k] - lo[k]);
    double volume = 1.0;
    int spanned = 0;
    for (Eigen::Index k = 0; k < dims; ++k) {
      spans_[k] = spans_direction(hi[k] - lo[k], largest);
      if (spans_[k]) {
        volume *= hi[k] - lo[k];
        ++spanned;
      }
      origin_[k] = lo[k];
    }
    // A uniform lattice with as many points as there are nodes, in the spanned dimensions:
    // extent / (points a side - 1), exactly the grid's spacing on a grid cloth.
    const double side = spanned > 0 ? std::pow(static_cast<double>(nodes), 1.0 / spanned) : 1.0;
    spacing_ = spanned > 0 && side > 1.0 ? std::pow(volume, 1.0 / spanned) / (side - 1.0) : 1.0;
  }
  const double H = spacing_ * std::pow(2.0, static_cast<double>(from + 1));
  std::array<Eigen::Index, 3> cells{1, 1, 1};  // lattice points a side
  for (Eigen::Index k = 0; k < dims; ++k)
    if (spans_[k])
      cells[k] = static_cast<Eigen::Index>(std::ceil((hi[k] - origin_[k]) / H - kSnap)) + 1;
  const Eigen::Index lattice = cells[0] * cells[1] * cells[2];

  // Each node's corners and weights, by lattice index.
  std::vector<std::array<std::pair<Eigen::Index, double>, 8>> corners(
      static_cast<std::size_t>(nodes));
  std::vector<int> count(static_cast<std::size_t>(nodes), 0);
  std::vector<int> coarse_of(static_cast<std::size_t>(lattice), -1);
  for (Eigen::Index p = 0; p < nodes; ++p) {
    bool any_free = false;
    for (Eigen::Index c = 0; c < bs; ++c) any_free = any_free || free[bs * p + c] > 0.0;
    if (!any_free) continue;
    std::array<Eigen::Index, 3> cell{0, 0, 0};
    std::array<double, 3> t{0.0, 0.0, 0.0};
    for (Eigen::Index k = 0; k < dims; ++k) {
      if (!spans_[k] || cells[k] < 2) continue;
      double s = (coordinate(p, k) - origin_[k]) / H;
      if (std::abs(s - std::round(s)) < kSnap) s = std::round(s);
      cell[k] = std::clamp(static_cast<Eigen::Index>(std::floor(s)), Eigen::Index{0}, cells[k] - 2);
      t[k] = s - static_cast<double>(cell[k]);
    }
    for (int corner = 0; corner < 8; ++corner) {
      double w = 1.0;
      Eigen::Index index = 0, stride = 1;
      for (Eigen::Index k = 0; k < 3; ++k) {
        const int up = (corner >> k) & 1;
        if (cells[k] < 2 && up) w = 0.0;
        w *= up ? t[k] : 1.0 - t[k];
        index += (cell[k] + up) * stride;
        stride *= cells[k];
      }
      if (w == 0.0) continue;
      corners[static_cast<std::size_t>(p)][static_cast<std::size_t>(count[p]++)] = {index, w};
      coarse_of[static_cast<std::size_t>(index)] = 0;
    }
  }
  // Kept lattice nodes, in lattice order.
  Level next;
  Eigen::Index kept = 0;
  for (Eigen::Index j = 0; j < lattice; ++j)
    if (coarse_of[static_cast<std::size_t>(j)] == 0)
      coarse_of[static_cast<std::size_t>(j)] = static_cast<int>(kept++);
  next.n = kept * bs;
  next.x.setZero(next.n);
  for (Eigen::Index j = 0; j < lattice; ++j) {
    const int J = coarse_of[static_cast<std::size_t>(j)];
    if (J < 0) continue;
    const std::array<Eigen::Index, 3> at{j % cells[0], (j / cells[0]) % cells[1],
                                         j / (cells[0] * cells[1])};
    for (Eigen::Index k = 0; k < dims; ++k)
      next.x[bs * J + k] = origin_[k] + H * static_cast<double>(at[k]);
  }
  // P by rows (fine DOFs), the same weights for each component; none on fixed DOFs.
  Rows& P = levels_[from].P;
  P = Rows{};
  P.start.push_back(0);
  std::vector<int> column_count(static_cast<std::size_t>(next.n), 0);
  for (Eigen::Index p = 0; p < nodes; ++p)
    for (Eigen::Index c = 0; c < bs; ++c) {
      if (free[bs * p + c] > 0.0) {
        std::vector<std::pair<int, double>> row;
        for (int e = 0; e < count[p]; ++e) {
          const auto& [index, w] =
              corners[static_cast<std::size_t>(p)][static_cast<std::size_t>(e)];
          row.emplace_back(static_cast<int>(bs) * coarse_of[static_cast<std::size_t>(index)] +
                               static_cast<int>(c),
                           w);
        }
        std::sort(row.begin(), row.end());
        for (const auto& [J, w] : row) {
          P.col.push_back(J);
          P.val.push_back(w);
          ++column_count[static_cast<std::size_t>(J)];
        }
      }
      P.start.push_back(static_cast<int>(P.col.size()));
    }
  // P^T by rows (coarse DOFs).
  Rows& Pt = levels_[from].Pt;
  Pt = Rows{};
  Pt.start.assign(static_cast<std::size_t>(next.n) + 1, 0);
  for (Eigen::Index J = 0; J < next.n; ++J)
    Pt.start[static_cast<std::size_t>(J) + 1] =
        Pt.start[static_cast<std::size_t>(J)] + column_count[static_cast<std::size_t>(J)];
  Pt.col.resize(P.col.size());
  Pt.val.resize(P.val.size());
  std::vector<int> fill(Pt.start.begin(), Pt.start.end() - 1);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int e = P.start[static_cast<std::size_t>(i)]; e < P.start[static_cast<std::size_t>(i) + 1];
         ++e) {
      const int slot = fill[static_cast<std::size_t>(P.col[static_cast<std::size_t>(e)])]++;
      Pt.col[static_cast<std::size_t>(slot)] = static_cast<int>(i);
      Pt.val[static_cast<std::size_t>(slot)] = P.val[static_cast<std::size_t>(e)];
    }
  for (Eigen::Index J = 0; J < next.n; ++J)
    if (column_count[static_cast<std::size_t>(J)] == 0) next.empty.push_back(static_cast<int>(J));
  levels_.push_back(std::move(next));
}

void GeometricMultigrid::galerkin_pattern(std::size_t from) {
  Level& fine = levels_[from];
  Level& coarse = levels_[from + 1];
  const SpMat& A = from == 0 ? *fine_ : fine.A;
  std::vector<int> mark(static_cast<std::size_t>(coarse.n), -1);
  // T = A P, row i = sum over A's row i (its column, A symmetric) of P's rows.
  fine.T = Rows{};
  fine.T.start.push_back(0);
  std::vector<int> row;
  for (Eigen::Index i = 0; i < fine.n; ++i) {
    row.clear();
    for (SpMat::InnerIterator it(A, i); it; ++it)
      for (int e = fine.P.start[static_cast<std::size_t>(it.row())];
           e < fine.P.start[static_cast<std::size_t>(it.row()) + 1]; ++e) {
        const int J = fine.P.col[static_cast<std::size_t>(e)];
        if (mark[static_cast<std::size_t>(J)] != i) {
          mark[static_cast<std::size_t>(J)] = static_cast<int>(i);
          row.push_back(J);
        }
      }
    std::sort(row.begin(), row.end());
    fine.T.col.insert(fine.T.col.end(), row.begin(), row.end());
    fine.T.start.push_back(static_cast<int>(fine.T.col.size()));
  }
  fine.T.val.assign(fine.T.col.size(), 0.0);
  // A_c = P^T T, row I = sum over P^T's row I of T's rows; the diagonal always.
  std::fill(mark.begin(), mark.end(), -1);
  std::vector<Eigen::Triplet<double>> entries;
  for (Eigen::Index I = 0; I < coarse.n; ++I) {
    mark[static_cast<std::size_t>(I)] = static_cast<int>(I);
    entries.emplace_back(I, I, 1.0);
    for (int e = fine.Pt.start[static_cast<std::size_t>(I)];
         e < fine.Pt.start[static_cast<std::size_t>(I) + 1]; ++e) {
      const int i = fine.Pt.col[static_cast<std::size_t>(e)];
      for (int f = fine.T.start[static_cast<std::size_t>(i)];
           f < fine.T.start[static_cast<std::size_t>(i) + 1]; ++f) {
        const int J = fine.T.col[static_cast<std::size_t>(f)];
        if (mark[static_cast<std::size_t>(J)] != I) {
          mark[static_cast<std::size_t>(J)] = static_cast<int>(I);
          entries.emplace_back(J, I, 1.0);  // column I holds row I (the pattern is symmetric)
        }
      }
    }
  }
  coarse.A.resize(coarse.n, coarse.n);
  coarse.A.setFromTriplets(entries.begin(), entries.end());
  coarse.A.makeCompressed();
  coarse.mirror.resize(static_cast<std::size_t>(coarse.A.nonZeros()));
  for (Eigen::Index col = 0; col < coarse.n; ++col)
    for (SpMat::InnerIterator it(coarse.A, col); it; ++it)
      coarse.mirror[static_cast<std::size_t>(&it.valueRef() - coarse.A.valuePtr())] =
          stored_offset(coarse.A, it.col(), it.row());
}

void GeometricMultigrid::galerkin_values(std::size_t from) {
  Level& fine = levels_[from];
  Level& coarse = levels_[from + 1];
  const SpMat& A = from == 0 ? *fine_ : fine.A;
  double* acc = accumulator_.data();
  // T = A P.
  for (Eigen::Index i = 0; i < fine.n; ++i) {
    for (SpMat::InnerIterator it(A, i); it; ++it) {
      const double a = it.value();
      for (int e = fine.P.start[static_cast<std::size_t>(it.row())];
           e < fine.P.start[static_cast<std::size_t>(it.row()) + 1]; ++e)
        acc[fine.P.col[static_cast<std::size_t>(e)]] += a * fine.P.val[static_cast<std::size_t>(e)];
    }
    for (int f = fine.T.start[static_cast<std::size_t>(i)];
         f < fine.T.start[static_cast<std::size_t>(i) + 1]; ++f) {
      double& s = acc[fine.T.col[static_cast<std::size_t>(f)]];
      fine.T.val[static_cast<std::size_t>(f)] = s;
      s = 0.0;
    }
  }
  // A_c = P^T T, column I as row I.
  double* values = coarse.A.valuePtr();
  const int* inner = coarse.A.innerIndexPtr();
  const int* outer = coarse.A.outerIndexPtr();
  for (Eigen::Index I = 0; I < coarse.n; ++I) {
    for (int e = fine.Pt.start[static_cast<std::size_t>(I)];
         e < fine.Pt.start[static_cast<std::size_t>(I) + 1]; ++e) {
      const int i = fine.Pt.col[static_cast<std::size_t>(e)];
      const double w = fine.Pt.val[static_cast<std::size_t>(e)];
      for (int f = fine.T.start[static_cast<std::size_t>(i)];
           f < fine.T.start[static_cast<std::size_t>(i) + 1]; ++f)
        acc[fine.T.col[static_cast<std::size_t>(f)]] += w * fine.T.val[static_cast<std::size_t>(f)];
    }
    for (int f = outer[I]; f < outer[I + 1]; ++f) {
      values[f] = acc[inner[f]];
      acc[inner[f]] = 0.0;
    }
  }
  // Exactly symmetric: the mean of each pair (the two row products round differently).
  for (std::size_t e = 0; e < coarse.mirror.size(); ++e) {
    const auto m = static_cast<std::size_t>(coarse.mirror[e]);
    if (m > e) values[e] = values[m] = 0.5 * (values[e] + values[m]);
  }
  for (int J : coarse.empty) values[stored_offset(coarse.A, J, J)] = 1.0;
}

bool GeometricMultigrid::block_inverses(Level& level) const {
  const SpMat& A = matrix(level);
  const double* a = A.valuePtr();
  const Eigen::Index bs = block_size(level.n);
  for (Eigen::Index p = 0; p < level.n / bs; ++p) {
    const int* offsets = level.diagonal_blocks.data() + bs * bs * p;
    double* inverse = level.block_inverse.data() + bs * bs * p;
    if (bs == 1) {
      const double d = offsets[0] >= 0 ? a[offsets[0]] : 0.0;
      if (!(d > 0.0)) return false;
      inverse[0] = 1.0 / d;
      continue;
    }
    Eigen::Matrix3d block;
    for (int e = 0; e < 9; ++e) block(e / 3, e % 3) = offsets[e] >= 0 ? a[offsets[e]] : 0.0;
    const Eigen::LLT<Eigen::Matrix3d> llt(block);
    if (llt.info() != Eigen::Success) return false;
    // Symmetric, so its storage order does not matter.
    Eigen::Map<Eigen::Matrix3d> inverse_block(inverse);
    inverse_block = llt.solve(Eigen::Matrix3d::Identity());
  }
  return true;
}

bool GeometricMultigrid::setup(const SpMat& A) {
  fine_ = &A;
  for (std::size_t l = 0; l + 1 < levels_.size(); ++l) galerkin_values(l);
  for (Level& l : levels_)
    if (!block_inverses(l)) return false;
  return coarsest_.factorize(levels_.size() == 1 ? A : levels_.back().A);
}

GeometricMultigrid::NodeRows GeometricMultigrid::node_rows(const Level& level, Eigen::Index p,
                                                           Eigen::Index c, Part part) const {
  const SpMat& A = matrix(level);
  const int* inner = A.innerIndexPtr();
  const int* outer = A.outerIndexPtr();
  const Eigen::Index row = block_size(level.n) * p + c;
  NodeRows rows{A.valuePtr(), inner, outer[row], outer[row + 1], 0, 0};
  if (level.blocked) {
    rows.d1 = outer[row + 1] - outer[row];
    rows.d2 = outer[row + 2] - outer[row];
  }
  if (part == Part::all) return rows;
  if (level.blocked) {
    rows.end = level.split[static_cast<std::size_t>(p)];  // the offset found in build()
  } else {
    const int bound = static_cast<int>(row - c);
    rows.end =
        static_cast<int>(std::lower_bound(inner + rows.begin, inner + rows.end, bound) - inner);
  }
  return rows;
}

void GeometricMultigrid::subtract_rows(const Level& level, Eigen::Index p, CRef z, Part part,
                                       std::array<double, 3>& s) const {
  if (level.blocked) {
    // The node's 3 rows share their columns: one pass reads each index and z once.
    const auto [a, inner, begin, end, d1, d2] = node_rows(level, p, 0, part);
    // kChains partial sums a row (entries e mod kChains): the sweep waits for each node's sums
    // before the next node can start, so their chains of additions are its critical path.
    constexpr int kChains = 4;
    std::array<std::array<double, 3>, kChains> sum{};
    int e = begin;
    for (; e + kChains <= end; e += kChains)
      for (int k = 0; k < kChains; ++k) {
        const double zj = z[inner[e + k]];
        sum[k][0] += a[e + k] * zj;
        sum[k][1] += a[e + k + d1] * zj;
        sum[k][2] += a[e + k + d2] * zj;
      }
    for (int k = 0; e < end; ++e, ++k) {
      const double zj = z[inner[e]];
      sum[k][0] += a[e] * zj;
      sum[k][1] += a[e + d1] * zj;
      sum[k][2] += a[e + d2] * zj;
    }
    for (std::size_t c = 0; c < 3; ++c) s[c] -= (sum[0][c] + sum[1][c]) + (sum[2][c] + sum[3][c]);
    return;
  }
  for (Eigen::Index c = 0; c < block_size(level.n); ++c) {
    const auto [a, inner, begin, end, d1, d2] = node_rows(level, p, c, part);
    double sum = 0.0;
    for (int e = begin; e < end; ++e) sum += a[e] * z[inner[e]];
    s[static_cast<std::size_t>(c)] -= sum;
  }
}

void GeometricMultigrid::scatter_rows(const Level& level, Eigen::Index p, CRef z, VRef r) const {
  if (level.blocked) {
    const auto [a, inner, begin, end, d1, d2] = node_rows(level, p, 0, Part::before);
    const double z0 = z[3 * p], z1 = z[3 * p + 1], z2 = z[3 * p + 2];
    for (int e = begin; e < end; ++e) r[inner[e]] -= a[e] * z0 + a[e + d1] * z1 + a[e + d2] * z2;
    return;
  }
  const Eigen::Index bs = block_size(level.n);
  for (Eigen::Index c = 0; c < bs; ++c) {
    const auto [a, inner, begin, end, d1, d2] = node_rows(level, p, c, Part::before);
    const double zc = z[bs * p + c];
    for (int e = begin; e < end; ++e) r[inner[e]] -= a[e] * zc;
  }
}

void GeometricMultigrid::prefetch_rows(const Level& level, Eigen::Index p) const {
  const SpMat& A = matrix(level);
  const Eigen::Index bs = block_size(level.n);
  const int* outer = A.outerIndexPtr();
  const int first = outer[bs * p], last = outer[bs * (p + 1)];
  if (last == first) return;
  constexpr int kDoublesALine = 8, kIndicesALine = 16;  // 64-byte cache lines
  const double* a = A.valuePtr();
  for (int e = first; e < last; e += kDoublesALine) __builtin_prefetch(a + e);
  __builtin_prefetch(a + last - 1);
  // A blocked node's sweep reads the indices of its first row only.
  const int indices_end = level.blocked ? outer[bs * p + 1] : last;
  const int* inner = A.innerIndexPtr();
  for (int e = first; e < indices_end; e += kIndicesALine) __builtin_prefetch(inner + e);
  __builtin_prefetch(inner + indices_end - 1);
}

void GeometricMultigrid::smooth(Level& level, bool forward, bool from_zero, bool residual) const {
  const Eigen::Index bs = block_size(level.n);
  const Eigen::Index nodes = level.n / bs;
  if (residual) level.r.setZero();
  for (Eigen::Index q = 0; q < nodes; ++q) {
    const Eigen::Index p = forward ? q : nodes - 1 - q;
    if (q + kPrefetchNodes < nodes)
      prefetch_rows(level, forward ? p + kPrefetchNodes : p - kPrefetchNodes);
    std::array<double, 3> s{};
    for (Eigen::Index c = 0; c < bs; ++c) s[static_cast<std::size_t>(c)] = level.b[bs * p + c];
    // From z = 0 (forward), node p's rows see only the nodes before it.
    subtract_rows(level, p, level.z, from_zero ? Part::before : Part::all, s);
    const double* inverse = level.block_inverse.data() + bs * bs * p;
    for (Eigen::Index r = 0; r < bs; ++r) {
      double d = 0.0;
      for (Eigen::Index c = 0; c < bs; ++c)
        d += inverse[bs * r + c] * s[static_cast<std::size_t>(c)];
      level.z[bs * p + r] = from_zero ? d : level.z[bs * p + r] + d;
    }
    if (residual) scatter_rows(level, p, level.z, level.r);
  }
}

void GeometricMultigrid::presmooth(Level& level) const {
  // After the first forward sweep from z = 0, b_p - (A z)_p = -(the upper triangle's row p) z,
  // since node p's update zeroed the rest: -sum over q > p of A_pq z_q = -sum of A_qp^T z_q,
  // the lower triangle's row q just read by the sweep, so the sweep subtracts it from r right
  // after z_q is known (A symmetric). One sweep and its residual read only the lower triangle,
  // once.
  if (sweeps_ == 1) {
    smooth(level, true, true, true);
    return;
  }
  smooth(level, true, true);
  for (int s = 1; s < sweeps_; ++s) smooth(level, true, false);
  const SpMat& A = matrix(level);
  level.r.noalias() = A.transpose() * level.z;  // A symmetric: a gather by columns
  level.r = level.b - level.r;
}

void GeometricMultigrid::multiply(const Rows& m, CRef x, VRef out, bool add) {
  for (Eigen::Index i = 0; i < out.size(); ++i) {
    double sum = 0.0;
    for (int e = m.start[static_cast<std::size_t>(i)]; e < m.start[static_cast<std::size_t>(i) + 1];
         ++e)
      sum += m.val[static_cast<std::size_t>(e)] * x[m.col[static_cast<std::size_t>(e)]];
    out[i] = add ? out[i] + sum : sum;
  }
}

void GeometricMultigrid::cycle(std::size_t l) {
  Level& level = levels_[l];
  if (l + 1 == levels_.size()) {
    coarsest_.solve(level.b, level.z);
    return;
  }
  presmooth(level);
  Level& next = levels_[l + 1];
  multiply(level.Pt, level.r, next.b, false);  // restrict the residual
  cycle(l + 1);
  multiply(level.P, next.z, level.z, true);  // add the prolonged correction
  for (int s = 0; s < sweeps_; ++s) smooth(level, false, false);
}

void GeometricMultigrid::apply(CRef r, VRef z) {
  levels_.front().b = r;
  cycle(0);
  z = levels_.front().z;
}

SpMat GeometricMultigrid::prolongation(int level) const {
  const Level& l = levels_[static_cast<std::size_t>(level)];
  std::vector<Eigen::Triplet<double>> entries;
  for (Eigen::Index i = 0; i < l.n; ++i)
    for (int e = l.P.start[static_cast<std::size_t>(i)];
         e < l.P.start[static_cast<std::size_t>(i) + 1]; ++e)
      entries.emplace_back(i, l.P.col[static_cast<std::size_t>(e)],
                           l.P.val[static_cast<std::size_t>(e)]);
  SpMat P(l.n, levels_[static_cast<std::size_t>(level) + 1].n);
  P.setFromTriplets(entries.begin(), entries.end());
  return P;
}

double GeometricMultigrid::bytes() const {
  double b = 8.0 * static_cast<double>(accumulator_.size());
  auto rows = [](const Rows& r) {
    return 4.0 * static_cast<double>(r.start.size() + r.col.size()) +
           8.0 * static_cast<double>(r.val.size());
  };
  for (const Level& l : levels_) {
    b += 8.0 * 4.0 * static_cast<double>(l.n);  // x, r, b, z
    b += 12.0 * static_cast<double>(l.A.nonZeros()) + 4.0 * static_cast<double>(l.mirror.size());
    b += 12.0 * static_cast<double>(l.block_inverse.size());
    b += 4.0 * static_cast<double>(l.split.size());
    b += rows(l.P) + rows(l.Pt) + rows(l.T);
  }
  return b + (coarsest_.analyzed() ? coarsest_.factor_bytes() : 0.0);
}

}  // namespace odestudy
