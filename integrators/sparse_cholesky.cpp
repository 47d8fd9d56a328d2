#include "odestudy/integrators/sparse_cholesky.hpp"

#include <dlfcn.h>
#include <fmt/format.h>

#include <Eigen/CholmodSupport>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace odestudy {

namespace {

// A threaded BLAS splits the supernodal updates' sums by its thread count, which depends on the
// machine and on the process's core binding (one core per MPI rank, two for a plain run): the
// factor, and every run that uses it, would then differ in the last bits between runs. One BLAS
// thread makes the factorization the same bits everywhere, as the project's own kernels are on
// any thread count. Through dlsym: the BLAS may be another than OpenBLAS (then nothing to do).
void single_threaded_blas() {
  using SetThreads = void (*)(int);
  if (void* set = dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))
    reinterpret_cast<SetThreads>(set)(1);
}

}  // namespace

struct SparseCholesky::Impl {
  cholmod_common common{};
  cholmod_factor* factor = nullptr;
  // The right-hand side's copy (CHOLMOD takes a non-const B) and the solve's workspaces.
  cholmod_dense* b = nullptr;
  cholmod_dense* x = nullptr;
  cholmod_dense* y = nullptr;
  cholmod_dense* e = nullptr;
  long failed_column = -1;
  double lnz = 0.0;  // of the analysis

  Impl() {
    single_threaded_blas();
    cholmod_start(&common);
    configure(Ordering::best);
  }
  // The ordering: CHOLMOD's default suite (a given permutation, AMD, METIS) keeps the one whose
  // factor has the fewest nonzeros, but stops after AMD when AMD's factor costs under 500 flops
  // a nonzero. On the cloth at h = 1/60 AMD's costs 495 at n = 128, where METIS's factor has 6%
  // fewer nonzeros and 20% fewer flops (9.94e6 against 1.057e7, 4.20e9 against 5.23e9 flops);
  // at n = 32 and 64 AMD's has fewer. The pattern is analyzed once, so best always tries the
  // whole suite (nmethods = 3: given, skipped without one; AMD; METIS).
  void configure(Ordering ordering) {
    cholmod_defaults(&common);
    if (ordering == Ordering::best) {
      common.nmethods = 3;
    } else {
      common.nmethods = 1;
      common.method[0].ordering = ordering == Ordering::amd ? CHOLMOD_AMD : CHOLMOD_METIS;
    }
    common.supernodal = CHOLMOD_SUPERNODAL;
    common.print = 0;  // failures are reported through factorize()'s result
    common.error_handler = nullptr;
  }
  ~Impl() {
    for (cholmod_dense** d : {&b, &x, &y, &e})
      if (*d != nullptr) cholmod_free_dense(d, &common);
    if (factor != nullptr) cholmod_free_factor(&factor, &common);
    cholmod_finish(&common);
  }
};

namespace {

// A's lower triangle as CHOLMOD's symmetric view of Eigen's storage (no copy).
cholmod_sparse lower_view(const SpMat& A) {
  return Eigen::viewAsCholmod(A.selfadjointView<Eigen::Lower>());
}

}  // namespace

SparseCholesky::SparseCholesky() : impl_(std::make_unique<Impl>()) {}
SparseCholesky::~SparseCholesky() = default;

void SparseCholesky::analyze(const SpMat& A, Ordering ordering) {
  Impl& m = *impl_;
  if (m.factor != nullptr) cholmod_free_factor(&m.factor, &m.common);
  cholmod_sparse view = lower_view(A);
  m.configure(ordering);
  m.factor = cholmod_analyze(&view, &m.common);
  m.lnz = m.common.lnz;
  if (m.factor == nullptr)
    throw std::runtime_error(
        fmt::format("CHOLMOD's symbolic analysis failed (status {})", m.common.status));
  if (m.b != nullptr) cholmod_free_dense(&m.b, &m.common);
  m.b = cholmod_zeros(A.rows(), 1, CHOLMOD_REAL, &m.common);
}

bool SparseCholesky::analyzed() const {
  return impl_->factor != nullptr;
}

bool SparseCholesky::factorize(const SpMat& A) {
  Impl& m = *impl_;
  cholmod_sparse view = lower_view(A);
  cholmod_factorize(&view, m.factor, &m.common);
  const bool ok = m.common.status == CHOLMOD_OK && m.factor->minor == m.factor->n;
  m.failed_column = ok ? -1 : static_cast<long>(m.factor->minor);
  return ok;
}

void SparseCholesky::solve(CRef b, VRef x) {
  Impl& m = *impl_;
  std::copy(b.data(), b.data() + b.size(), static_cast<double*>(m.b->x));
  cholmod_solve2(CHOLMOD_A, m.factor, m.b, nullptr, &m.x, nullptr, &m.y, &m.e, &m.common);
  const double* solution = static_cast<const double*>(m.x->x);
  std::copy(solution, solution + x.size(), x.data());
}

double SparseCholesky::factor_entries() const {
  const cholmod_factor* L = impl_->factor;
  if (L == nullptr) return 0.0;
  return L->is_super ? static_cast<double>(L->xsize) : impl_->common.lnz;
}

double SparseCholesky::factor_bytes() const {
  const cholmod_factor* L = impl_->factor;
  if (L == nullptr) return 0.0;
  // Values, the supernodes' row indices (ssize) and the per-column arrays (perm, colcount).
  const double index_bytes = static_cast<double>(sizeof(int));
  return 8.0 * factor_entries() +
         index_bytes * (static_cast<double>(L->is_super ? L->ssize : L->nzmax) +
                        4.0 * static_cast<double>(L->n));
}

double SparseCholesky::factor_nonzeros() const {
  return impl_->lnz;
}

std::string SparseCholesky::ordering() const {
  const cholmod_factor* L = impl_->factor;
  if (L == nullptr) return "none";
  switch (L->ordering) {
    case CHOLMOD_NATURAL:
    case CHOLMOD_POSTORDERED:
      return "natural";
    case CHOLMOD_GIVEN:
      return "given";
    case CHOLMOD_AMD:
      return "amd";
    case CHOLMOD_METIS:
      return "metis";
    case CHOLMOD_NESDIS:
      return "nesdis";
    default:
      return "other";
  }
}

double SparseCholesky::factorization_flops() const {
  return impl_->common.fl;
}

long SparseCholesky::failed_column() const {
  return impl_->failed_column;
}

void IncompleteCholesky::analyze(const SpMat& A) {
  const Eigen::Index n = A.rows();
  std::vector<Eigen::Triplet<double>> lower;
  from_a_.clear();
  for (Eigen::Index col = 0; col < n; ++col)
    for (SpMat::InnerIterator it(A, col); it; ++it)
      if (it.row() >= col) lower.emplace_back(it.row(), col, 0.0);
  L_.resize(n, n);
  L_.setFromTriplets(lower.begin(), lower.end());
  L_.makeCompressed();
  // A's entries were visited in column order with sorted rows, as L's are stored.
  for (Eigen::Index col = 0; col < n; ++col)
    for (SpMat::InnerIterator it(A, col); it; ++it)
      if (it.row() >= col) from_a_.push_back(static_cast<int>(&it.value() - A.valuePtr()));
  position_.assign(static_cast<std::size_t>(n), -1);
}

bool IncompleteCholesky::factorize(const SpMat& A) {
  for (double alpha = 0.0; alpha <= 1e3; alpha = alpha == 0.0 ? 1e-3 : 2.0 * alpha) {
    if (factorize_shifted(A, alpha)) {
      shift_ = alpha;
      return true;
    }
  }
  return false;
}

bool IncompleteCholesky::factorize_shifted(const SpMat& A, double alpha) {
  const int* outer = L_.outerIndexPtr();
  const int* row = L_.innerIndexPtr();
  double* l = L_.valuePtr();
  const double* a = A.valuePtr();
  const Eigen::Index n = L_.cols();
  for (std::size_t e = 0; e < from_a_.size(); ++e) l[e] = a[from_a_[e]];
  // The diagonal is the first entry of each column (rows sorted, row >= col).
  for (Eigen::Index j = 0; j < n; ++j) l[outer[j]] *= 1.0 + alpha;
  for (Eigen::Index j = 0; j < n; ++j) {
    const int diagonal = outer[j];
    const int end = outer[j + 1];
    if (!(l[diagonal] > 0.0)) return false;
    const double d = std::sqrt(l[diagonal]);
    l[diagonal] = d;
    for (int p = diagonal + 1; p < end; ++p) l[p] /= d;
    // L(i, k) -= L(i, j) L(k, j) for i >= k > j, where (i, k) is in the pattern.
    for (int p = diagonal + 1; p < end; ++p) {
      const int k = row[p];
      for (int q = outer[k]; q < outer[k + 1]; ++q) position_[static_cast<std::size_t>(row[q])] = q;
      const double lkj = l[p];
      for (int r = p; r < end; ++r) {
        const int target = position_[static_cast<std::size_t>(row[r])];
        if (target >= 0) l[target] -= l[r] * lkj;
      }
      for (int q = outer[k]; q < outer[k + 1]; ++q)
        position_[static_cast<std::size_t>(row[q])] = -1;
    }
  }
  return true;
}

void IncompleteCholesky::solve(CRef b, VRef x) const {
  const int* outer = L_.outerIndexPtr();
  const int* row = L_.innerIndexPtr();
  const double* l = L_.valuePtr();
  const Eigen::Index n = L_.cols();
  if (x.data() != b.data()) x = b;
  // L y = b, column by column
  for (Eigen::Index j = 0; j < n; ++j) {
    const double yj = x[j] / l[outer[j]];
    x[j] = yj;
    for (int p = outer[j] + 1; p < outer[j + 1]; ++p) x[row[p]] -= l[p] * yj;
  }
  // L^T x = y: row j of L^T is column j of L
  for (Eigen::Index j = n - 1; j >= 0; --j) {
    double s = x[j];
    for (int p = outer[j] + 1; p < outer[j + 1]; ++p) s -= l[p] * x[row[p]];
    x[j] = s / l[outer[j]];
  }
}

double IncompleteCholesky::bytes() const {
  return 12.0 * static_cast<double>(L_.nonZeros()) + 8.0 * static_cast<double>(L_.cols());
}

std::string blas_description() {
  using Config = char* (*)();
  if (void* config = dlsym(RTLD_DEFAULT, "openblas_get_config"))
    return fmt::format("OpenBLAS ({})", reinterpret_cast<Config>(config)());
  Dl_info info{};
  if (void* dgemm = dlsym(RTLD_DEFAULT, "dgemm_"); dgemm != nullptr && dladdr(dgemm, &info) != 0)
    return fmt::format("dgemm_ from {}", info.dli_fname);
  return "no BLAS loaded";
}

}  // namespace odestudy
