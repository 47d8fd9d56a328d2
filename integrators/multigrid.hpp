// Geometric multigrid on the rest configuration of a spring network, the preconditioner of
// solver=mg (linearized_implicit.hpp). General for any network whose particles have positions
// at init() (a cloth grid, a tet-mesh soft body), not tied to a grid's indices.
//
// Levels. The fine level's nodes are the particles at their positions when the hierarchy is
// built (the initial state: the flat cloth, the undeformed body). Its spacing is that of a
// uniform lattice filling the bounding box with as many points as there are particles, in the
// dimensions the positions span (extent above 1e-6 of the largest: a flat cloth is 2D, a body
// 3D). The next level's nodes lie on the lattice of twice that spacing, from the box's corner;
// every fine node i is interpolated from the 2^d corners J of its lattice cell by multilinear
// weights w_iJ of its position, the same weight for each of the 3 components (P (x) I3: a
// translation is reproduced exactly, a linear function of the rest coordinates, as
// infinitesimal rotations are, exactly too). Lattice nodes that no free fine DOF weights are
// dropped; fixed DOFs (inverse mass 0) have zero rows of P, so the coarse space never moves
// them, and a coarse component whose column of P is empty (all its fine DOFs fixed) gets the
// identity row, as the fixed DOFs of A do. The same construction on the coarse nodes' positions
// gives the next level, until a level has at most coarsest_dofs unknowns (or coarsening stops
// shrinking it); that one is solved by CHOLMOD's Cholesky (sparse_cholesky.hpp).
//
// Coarse operators: A_l+1 = P_l^T A_l P_l (Galerkin), refilled every step by setup() from the
// fine A: the patterns of T = A P and of P^T T are found once in build() (Gustavson's
// row-by-row product on the patterns), and setup() runs the same row products on the values
// through a dense accumulator sized in build(): no allocation per step. A_l+1 is then made
// exactly symmetric (the mean of each entry and its mirror, a map made in build()).
//
// The V-cycle, z = B r: on each level, presmooth with `sweeps` forward block Gauss-Seidel
// sweeps (3x3 particle blocks, their inverses computed in setup()) from z = 0, restrict the
// residual r - A z by P^T, recurse, add P times the coarse correction, and postsmooth with the
// same number of backward sweeps; the coarsest level is solved exactly. The backward sweep is
// the adjoint of the forward one in the A inner product, so B is symmetric; B is positive
// definite because block Gauss-Seidel on an SPD A is an A-norm contraction (M + M^T - A = the
// block diagonal, SPD; Hackbusch, "Multi-Grid Methods and Applications", 1985, and Briggs,
// Henson, McCormick, "A Multigrid Tutorial", 2nd ed., ch. 10 on the Galerkin V-cycle as a CG
// preconditioner). tests/test_multigrid.cpp measures both properties.
#pragma once

#include <array>
#include <vector>

#include "odestudy/integrators/sparse_cholesky.hpp"
#include "odestudy/problems/problem.hpp"

namespace odestudy {

// Whether a coordinate direction of extent `extent` counts as spanned by positions whose
// largest extent is `largest`: above 1e-6 of it (a flat cloth spans 2 directions, a body 3).
inline bool spans_direction(double extent, double largest) {
  return largest > 0.0 && extent > 1e-6 * largest;
}
// The number of directions the positions (3 per particle) span, by spans_direction.
int spanned_dimensions(CRef positions);

class GeometricMultigrid {
 public:
  // The coarsest level's unknowns at most (a CHOLMOD factorization of a few hundred to a
  // thousand unknowns costs about what one fine smoothing sweep does at n = 64).
  static constexpr Eigen::Index kCoarsestDofs = 1000;

  // The hierarchy for A's pattern (symmetric, both triangles; 3 DOFs a particle, x_3i+c its
  // component c) from the particles' positions (3 per particle, as x); free: 1 on free DOFs, 0
  // on fixed ones. Allocates.
  void build(CRef positions, const SpMat& A, CRef free, int sweeps = 1,
             Eigen::Index coarsest_dofs = kCoarsestDofs);
  bool built() const { return !levels_.empty(); }
  // The coarse operators, the smoothers' block inverses and the coarsest factorization from
  // this A (the pattern of build()); false when A is found not positive definite (a diagonal
  // block or the coarsest factorization). No allocation of ours (CHOLMOD's numeric
  // factorization of the coarsest level allocates and frees its own temporaries).
  [[nodiscard]] bool setup(const SpMat& A);
  // z = B r, one V-cycle; r and z of the fine DOFs, not aliased. No allocation.
  void apply(CRef r, VRef z);

  // The levels, 0 the fine one, and their unknowns; the coarsest is solved directly.
  int levels() const { return static_cast<int>(levels_.size()); }
  Eigen::Index dofs(int level) const { return levels_[static_cast<std::size_t>(level)].n; }
  // P_l: level l's DOFs from level l + 1's (l < levels() - 1), and A_l+1 after setup().
  SpMat prolongation(int level) const;
  const SpMat& coarse_matrix(int level) const {
    return levels_[static_cast<std::size_t>(level) + 1].A;
  }
  // Level l + 1's nodes' positions (3 per node; the fine level's are the particles').
  const Vec& positions(int level) const { return levels_[static_cast<std::size_t>(level)].x; }
  // Bytes of the hierarchy's storage (P, P^T, T, the coarse matrices, vectors, the factor).
  double bytes() const;

 private:
  // Compressed rows: start[i] .. start[i + 1] index col and val.
  struct Rows {
    std::vector<int> start, col;
    std::vector<double> val;
  };
  struct Level {
    Eigen::Index n = 0;       // DOFs
    Vec x;                    // node positions, 3 per node
    SpMat A;                  // levels > 0: the Galerkin operator (level 0: the caller's A)
    std::vector<int> mirror;  // for each entry of A (levels > 0), the offset of its transpose
    std::vector<int> empty;   // DOFs with an empty column of P above: identity rows
    std::vector<int> diagonal_blocks;  // 9 value offsets per node, row-major block
    bool blocked = false;              // 3 DOFs a node whose 3 columns of A share one pattern
    // blocked: for each node p, the offset of the first entry of column 3p in a row >= 3p
    // (where the forward sweep from z = 0 stops reading node p's rows).
    std::vector<int> split;
    std::vector<double> block_inverse;  // 9 per node
    Rows P, Pt, T;  // to the next level (none on the coarsest): P, P^T and T = A P
    Vec r, b, z;    // residual, right-hand side, solution
  };

  // The level's matrix: the caller's A of the last setup() on the fine level, else A_l.
  const SpMat& matrix(const Level& level) const {
    return &level == &levels_.front() ? *fine_ : level.A;
  }
  // Level `from`'s P from its nodes' positions; appends the next level (nodes, positions).
  void coarsen(std::size_t from, CRef free);
  // The patterns of T = A P and of the next level's A, with their maps.
  void galerkin_pattern(std::size_t from);
  void galerkin_values(std::size_t from);
  bool block_inverses(Level& level) const;
  // Which of node p's rows' entries a sweep reads: all, or those in the columns of the nodes
  // before p.
  enum class Part { all, before };
  // Row c of node p in the level's A: its values and indices, the value offsets [begin, end) of
  // `part` of it, and (blocked, c = 0) the offsets of the node's other 2 rows' entries from it.
  struct NodeRows {
    const double* a;
    const int* inner;
    int begin, end, d1, d2;
  };
  NodeRows node_rows(const Level& level, Eigen::Index p, Eigen::Index c, Part part) const;
  // s_c -= sum over the entries of `part` of node p's row c of a z.
  void subtract_rows(const Level& level, Eigen::Index p, CRef z, Part part,
                     std::array<double, 3>& s) const;
  // r_j -= A_(bs p + c) j z_(bs p + c) over the entries of node p's rows before p: the
  // transposes of the upper triangle's entries A_j(bs p + c), A symmetric.
  void scatter_rows(const Level& level, Eigen::Index p, CRef z, VRef r) const;
  // Asks the cache for node p's entries of A: a sweep prefetches kPrefetchNodes nodes ahead of
  // the one it updates (each node waits for the one before, so without it a sweep waits on
  // memory, worst in the backward sweep, which walks A against the hardware prefetcher).
  static constexpr Eigen::Index kPrefetchNodes = 8;
  void prefetch_rows(const Level& level, Eigen::Index p) const;
  // One block Gauss-Seidel sweep on level.z for level.b (from z = 0: forward, z overwritten;
  // with residual, also level.r = level.b - A level.z from the lower triangle's entries).
  void smooth(Level& level, bool forward, bool from_zero, bool residual = false) const;
  // The presmoothing sweeps from z = 0 into level.z and their residual into level.r.
  void presmooth(Level& level) const;
  // out = m x, or out += m x.
  static void multiply(const Rows& m, CRef x, VRef out, bool add);
  void cycle(std::size_t l);

  std::vector<Level> levels_;
  std::vector<double> accumulator_;  // dense row of the widest level, zero between uses
  const SpMat* fine_ = nullptr;      // the A of the last setup()
  // The lattice: which dimensions the fine positions span, its origin and the fine spacing.
  std::array<bool, 3> spans_{};
  std::array<double, 3> origin_{};
  double spacing_ = 1.0;
  int sweeps_ = 1;
  SparseCholesky coarsest_;
};

}  // namespace odestudy
