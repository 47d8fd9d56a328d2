// Direct and incomplete Cholesky factorizations of a symmetric positive definite sparse
// matrix with a fixed pattern, for the linearized implicit methods (linearized_implicit.hpp):
// the pattern is analyzed once, the values are factorized as often as they change, and the
// solves reuse workspaces sized at the first one (no allocation of ours in factorize() or
// solve()).
//
// SparseCholesky: A = P^T L L^T P by CHOLMOD's supernodal factorization (T. A. Davis,
// "Direct Methods for Sparse Linear Systems", SIAM 2006; Y. Chen, T. A. Davis, W. W. Hager
// and S. Rajamanickam, "Algorithm 887: CHOLMOD", ACM TOMS 35(3), 2008), the fill-reducing
// ordering P (AMD or METIS, whichever fills less; both always tried) chosen by the symbolic
// analysis, which also gives the factor's size and flop count before any value is known.
// CHOLMOD's numeric factorization allocates its own temporaries (a permuted copy of A, the
// supernodal update matrix) per call and frees them; its solve allocates nothing after the
// first.
//
// IncompleteCholesky: IC(0), L with the pattern of A's lower triangle in A's own (grid)
// order, L L^T = A on that pattern (Saad, "Iterative Methods for Sparse Linear Systems",
// 2nd ed., section 10.3.2). IC(0) exists for M-matrices; for other SPD matrices a pivot can
// be <= 0, and then it restarts on A + alpha diag(A) with alpha = 1e-3, doubled until it
// succeeds (the shift of T. A. Manteuffel, Math. Comp. 34, 1980, as Eigen's
// IncompleteCholesky does).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "odestudy/problems/problem.hpp"

namespace odestudy {

class SparseCholesky {
 public:
  SparseCholesky();
  ~SparseCholesky();
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;

  // The fill-reducing orderings analyze() may try: the one of AMD and METIS whose factor has
  // fewer nonzeros (best), or one alone.
  enum class Ordering { best, amd, metis };
  // Symbolic analysis of A's pattern (A symmetric, both triangles stored; the lower one is
  // read). Allocates the factor's structure.
  void analyze(const SpMat& A, Ordering ordering = Ordering::best);
  bool analyzed() const;
  // Numeric factorization of A (the analyzed pattern); false when A is not positive definite.
  [[nodiscard]] bool factorize(const SpMat& A);
  // x = A^-1 b with the last successful factorization; x may not alias b.
  void solve(CRef b, VRef x);

  // From the symbolic analysis: the factor's stored entries (supernodal: with the zeros of
  // its dense blocks), its bytes (values and indices), and the flops of one factorization.
  double factor_entries() const;
  double factor_bytes() const;
  double factorization_flops() const;
  // The factor's nonzeros without the supernodal blocks' zeros (CHOLMOD's lnz, by which it
  // picks the ordering).
  double factor_nonzeros() const;
  // The fill-reducing ordering the analysis chose: "amd", "metis", ... ("none" before it).
  std::string ordering() const;
  // The column at which the last factorize() found A not positive definite.
  long failed_column() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class IncompleteCholesky {
 public:
  // L's pattern from A's lower triangle, and the workspace. Allocates.
  void analyze(const SpMat& A);
  // IC(0) of A, shifted when a pivot is not positive; false only when no shift up to
  // alpha = 1e3 gave positive pivots.
  [[nodiscard]] bool factorize(const SpMat& A);
  // x = (L L^T)^-1 b; x may alias b.
  void solve(CRef b, VRef x) const;
  double shift() const { return shift_; }  // the alpha of the last factorization
  double bytes() const;

 private:
  bool factorize_shifted(const SpMat& A, double alpha);

  SpMat L_;
  std::vector<int> from_a_;    // for every entry of L, the value offset of the same entry in A
  std::vector<int> position_;  // scatter map of one column's rows, -1 elsewhere
  double shift_ = 0.0;
};

// Which BLAS the process runs on: OpenBLAS's configuration string when the library loaded is
// OpenBLAS, else the file that provides dgemm_.
std::string blas_description();

}  // namespace odestudy
