#include "odestudy/integrators/linearized_implicit.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "odestudy/problems/network/parallel.hpp"

namespace odestudy {

namespace cg_kernels {

namespace {

// Vectors shorter than this run on one thread: a parallel region costs more than the pass.
constexpr Eigen::Index kParallelLength = 1 << 15;

// Calls block(begin, length) for the kCgBlocks fixed blocks of [0, n) and returns the sum of
// their results, added in block order.
template <class Block>
double blocked_sum(Eigen::Index n, const Block& block) {
  std::array<double, kCgBlocks> sums{};
  const Eigen::Index size = (n + kCgBlocks - 1) / kCgBlocks;
  const int threads = n >= kParallelLength ? kernel_threads() : 1;
#ifdef _OPENMP
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1)
#else
  (void)threads;
#endif
  for (Eigen::Index b = 0; b < kCgBlocks; ++b) {
    const Eigen::Index begin = std::min(n, b * size);
    sums[static_cast<std::size_t>(b)] = block(begin, std::min(n, begin + size) - begin);
  }
  double total = 0.0;
  for (double s : sums) total += s;
  return total;
}

}  // namespace

double dot(CRef a, CRef b) {
  return blocked_sum(a.size(), [&](Eigen::Index i, Eigen::Index m) {
    return a.segment(i, m).dot(b.segment(i, m));
  });
}

double update_solution(double alpha, CRef p, CRef Ap, VRef x, VRef r) {
  return blocked_sum(p.size(), [&](Eigen::Index i, Eigen::Index m) {
    x.segment(i, m) += alpha * p.segment(i, m);
    r.segment(i, m) -= alpha * Ap.segment(i, m);
    return r.segment(i, m).squaredNorm();
  });
}

double precondition(CRef d, CRef r, VRef z) {
  return blocked_sum(r.size(), [&](Eigen::Index i, Eigen::Index m) {
    z.segment(i, m) = d.segment(i, m).cwiseProduct(r.segment(i, m));
    return r.segment(i, m).dot(z.segment(i, m));
  });
}

void update_direction(double beta, CRef z, VRef p) {
  blocked_sum(p.size(), [&](Eigen::Index i, Eigen::Index m) {
    p.segment(i, m) = z.segment(i, m) + beta * p.segment(i, m);
    return 0.0;
  });
}

}  // namespace cg_kernels

namespace {

std::vector<int> copy_indices(const int* begin, Eigen::Index count) {
  return std::vector<int>(begin, begin + count);
}

bool same_indices(const SpMat& m, const std::vector<int>& outer, const std::vector<int>& inner) {
  return m.isCompressed() && static_cast<std::size_t>(m.outerSize() + 1) == outer.size() &&
         static_cast<std::size_t>(m.nonZeros()) == inner.size() &&
         std::equal(outer.begin(), outer.end(), m.outerIndexPtr()) &&
         std::equal(inner.begin(), inner.end(), m.innerIndexPtr());
}

// The value offset of entry (row, col) in the compressed column-major matrix m.
int offset_of(const SpMat& m, Eigen::Index row, Eigen::Index col) {
  const int* inner = m.innerIndexPtr();
  const int* begin = inner + m.outerIndexPtr()[col];
  const int* end = inner + m.outerIndexPtr()[col + 1];
  return static_cast<int>(std::lower_bound(begin, end, static_cast<int>(row)) - inner);
}

// For every stored entry of `from`, its value offset in `to` (whose pattern contains it).
std::vector<int> offsets_in(const SpMat& from, const SpMat& to) {
  std::vector<int> map;
  map.reserve(static_cast<std::size_t>(from.nonZeros()));
  for (Eigen::Index col = 0; col < from.outerSize(); ++col)
    for (SpMat::InnerIterator it(from, col); it; ++it)
      map.push_back(offset_of(to, it.row(), it.col()));
  return map;
}

// The `solver` option's names, one table for the spec, the parse and solver_name(); the
// default (auto) last.
struct SolverName {
  const char* name;
  LinearSolver solver;
};
constexpr std::array<SolverName, 6> kSolverNames = {{{"jacobi", LinearSolver::jacobi},
                                                     {"ic", LinearSolver::ic},
                                                     {"cholmod", LinearSolver::cholmod},
                                                     {"factor-pcg", LinearSolver::factor_pcg},
                                                     {"mg", LinearSolver::mg},
                                                     {"auto", LinearSolver::automatic}}};

std::vector<std::string> solver_names() {
  std::vector<std::string> names;
  for (const SolverName& n : kSolverNames) names.emplace_back(n.name);
  return names;
}

}  // namespace

std::vector<ParameterSpec> linear_solve_option_specs() {
  return {
      ParameterSpec::flag("definite", true,
                          "K with compressed springs' transverse term dropped (M - h^2 K SPD); "
                          "false: the notes' K, which may make the system indefinite"),
      ParameterSpec::positive("cg_tol", 1e-8, "CG stopping tolerance on |r| / |b|"),
      ParameterSpec::integer("cg_max_iter", 1000, 1, 1000000000, "CG iteration cap per step"),
      ParameterSpec::flag(
          "matrix_free", false,
          "products K p without assembling K, by the CG of solver=jacobi (Jacobi then "
          "uses diag(M))"),
      ParameterSpec::choice("preconditioner", {"jacobi", "none"}, 0,
                            "the preconditioner of solver=jacobi (none: plain CG, selects it)"),
      ParameterSpec::choice(
          "solver", solver_names(), kSolverNames.size() - 1,
          "linear solver: Jacobi CG, IC(0) CG, CHOLMOD Cholesky each step, CG "
          "preconditioned by an earlier step's CHOLMOD factor, CG preconditioned by a "
          "geometric multigrid V-cycle; auto: ic below 3 * 32^2 unknowns, mg from there (ic on a "
          "body), Jacobi CG on a step it provably solves in at most 50 iterations"),
      ParameterSpec::flag("fallback", true,
                          "redo a CG solve that reaches cg_max_iter with CHOLMOD (the pattern "
                          "is analyzed at setup)"),
      ParameterSpec::integer("refactor_iter", 0, 0, 1000000000,
                             "factor-pcg: refactorize after a step of more CG iterations; 0: "
                             "when a step costs more than the average since the factorization"),
  };
}

LinearSolveOptions linear_solve_options(const Parameters& options) {
  LinearSolveOptions o;
  o.definite = options.flag("definite");
  o.tol = options.real("cg_tol");
  o.max_iterations = options.integer("cg_max_iter");
  o.matrix_free = options.flag("matrix_free");
  o.jacobi = options.choice("preconditioner") == "jacobi";
  const std::string& solver = options.choice("solver");
  o.solver = std::find_if(kSolverNames.begin(), kSolverNames.end(), [&](const SolverName& n) {
               return solver == n.name;
             })->solver;  // the spec accepts only these names
  o.fallback = options.flag("fallback");
  o.refactor_iterations = options.integer("refactor_iter");
  // matrix_free=true and preconditioner=none are the CG's own options: they select it over
  // the default direct solver, and contradict a solver that factorizes the assembled matrix.
  if (o.matrix_free || !o.jacobi) {
    if (o.solver == LinearSolver::ic || o.solver == LinearSolver::factor_pcg ||
        o.solver == LinearSolver::mg)
      throw InvalidParameter(fmt::format(
          "{} needs solver=jacobi (or the default): solver={} factorizes the assembled matrix",
          o.matrix_free ? "matrix_free=true" : "preconditioner=none", solver));
    o.solver = LinearSolver::jacobi;
  }
  return o;
}

double factorization_iterations(double flops, double factor_entries, double a_entries) {
  const double rate_ratio = 0.75 + flops / factor_entries / 92.0;
  return flops / (rate_ratio * (4.0 * factor_entries + 2.0 * a_entries));
}

LinearSolver chosen_solver(LinearSolver requested, double dofs, int dimensions) {
  if (requested != LinearSolver::automatic) return requested;
  if (dimensions > 2) return LinearSolver::ic;
  return dofs < static_cast<double>(kAutoIcDofs) ? LinearSolver::ic : LinearSolver::mg;
}

double jacobi_cg_iteration_bound(const SpMat& A, double tol) {
  constexpr double kNone = std::numeric_limits<double>::infinity();
  double r = 0.0, smallest = kNone, largest = 0.0;
  for (Eigen::Index col = 0; col < A.outerSize(); ++col) {
    double diagonal = 0.0, off = 0.0;
    for (SpMat::InnerIterator it(A, col); it; ++it) {
      if (it.row() == col) {
        diagonal = it.value();
      } else {
        off += std::abs(it.value());
      }
    }
    if (!(diagonal > 0.0)) return kNone;
    r = std::max(r, off / diagonal);  // a column of the symmetric A is its row
    if (!(r < 1.0)) return kNone;
    smallest = std::min(smallest, diagonal);
    largest = std::max(largest, diagonal);
  }
  if (A.outerSize() == 0) return 0.0;
  const double kappa = (1.0 + r) / (1.0 - r);
  const double root = std::sqrt(kappa);
  const double residual_factor = 2.0 * root * std::sqrt(largest / smallest) / tol;
  if (residual_factor <= 1.0) return 0.0;
  if (r == 0.0) return 1.0;  // A diagonal: Jacobi is its inverse
  return std::ceil(std::log(residual_factor) / std::log((root + 1.0) / (root - 1.0)));
}

const char* solver_name(LinearSolver solver) {
  return std::find_if(kSolverNames.begin(), kSolverNames.end(),
                      [&](const SolverName& n) { return n.solver == solver; })
      ->name;
}

double linearized_implicit_bytes(const NetworkSize& size, LinearSolveOptions options) {
  const double dofs = size.dofs();
  options.solver = chosen_solver(options.solver, dofs, size.dimensions);
  const double k = size.jacobian_entries();
  // x, v, f, Kv, b, dv, the matrix-free scratch, mass, free, the diagonal and CG's four.
  double bytes = 17.0 * 8.0 * dofs;
  if (options.matrix_free) return bytes + 12.0 * k;  // D only
  // K, D and A (value and row index each), their value maps and the copies of their indices.
  bytes += 3.0 * 12.0 * k + 2.0 * 4.0 * k + 2.0 * 8.0 * k;
  if (options.solver == LinearSolver::ic) bytes += 16.0 * (k / 2.0 + dofs);
  if (options.solver == LinearSolver::mg) bytes += kMultigridEntryBytes * k;
  if (options.solver == LinearSolver::cholmod || options.solver == LinearSolver::factor_pcg ||
      options.fallback) {
    const double entries = kFactorFill * dofs * std::log2(std::max(2.0, size.particles));
    // The factor's values and (at most as many) row indices; the numeric factorization's
    // temporaries: the permuted lower triangle of A and the column-count workspaces.
    bytes += 12.0 * entries + 12.0 * k / 2.0 + 64.0 * dofs;
  }
  return bytes;
}

LinearizedImplicitEuler::LinearizedImplicitEuler(const MethodInfo& info, bool implicit_damping,
                                                 LinearSolveOptions options)
    : info_(info),
      implicit_damping_(implicit_damping),
      requested_solver_(options.solver),
      options_(options),
      kind_(options.definite ? Stiffness::spring_definite : Stiffness::spring) {}

std::optional<std::string> LinearizedImplicitEuler::not_applicable(const Problem& p) const {
  if (auto reason = requires_mechanical(p, info_.name)) return reason;
  if (!p.mechanical()->has_force_jacobians())
    return fmt::format("{} solves with the stiffness matrix K = df/dx; {} provides none",
                       info_.name, p.name());
  return std::nullopt;
}

void LinearizedImplicitEuler::init(const Problem& p, double t0, const Vec& y0) {
  system_ = p.mechanical();
  const MechanicalSystem& m = *system_;
  const Eigen::Index n = m.dofs();
  damping_ = implicit_damping_ && m.velocity_dependent();
  for (Vec* v : {&x_, &v_, &f_, &kv_, &b_, &dv_, &q_, &kq_, &dq_}) v->resize(n);
  cg_.resize(n);
  const Vec& w = m.inverse_mass();
  free_ = (w.array() > 0.0).cast<double>().matrix();
  mass_ = (w.array() > 0.0).select(w.array().inverse(), 0.0).matrix();
  inverse_diagonal_ = Vec::Ones(n);
  // Matrix-free Jacobi: diag(M), as diag(K) is not known without assembly.
  if (options_.matrix_free && options_.jacobi) inverse_diagonal_ = (w.array() > 0.0).select(w, 1.0);

  m.split(y0, x_, v_);
  rest_ = x_;
  options_.solver =
      chosen_solver(requested_solver_, static_cast<double>(n), spanned_dimensions(x_));
  step_solver_ = options_.solver;
  jacobi_steps_ = 0;
  // One Jacobian evaluation learns the patterns that step() refills.
  if (!options_.matrix_free) {
    m.force_jacobians(t0, x_, v_, &K_, damping_ ? &D_ : nullptr, kind_);
    build_system_pattern();
  } else if (damping_) {
    m.force_jacobians(t0, x_, v_, nullptr, &D_, kind_);
  }
}

void ImplicitSystemMatrix::build(const SpMat& K, const SpMat* D, const Vec& inverse_mass) {
  const Eigen::Index n = K.rows();
  free_ = (inverse_mass.array() > 0.0).cast<double>().matrix();
  mass_ = (inverse_mass.array() > 0.0).select(inverse_mass.array().inverse(), 0.0).matrix();
  std::vector<Eigen::Triplet<double>> entries;
  for (Eigen::Index i = 0; i < n; ++i) entries.emplace_back(i, i, 1.0);
  auto add_pattern = [&](const SpMat& m) {
    for (Eigen::Index col = 0; col < m.outerSize(); ++col)
      for (SpMat::InnerIterator it(m, col); it; ++it) entries.emplace_back(it.row(), it.col(), 1.0);
  };
  add_pattern(K);
  if (D != nullptr) add_pattern(*D);
  A_.resize(n, n);
  A_.setFromTriplets(entries.begin(), entries.end());
  A_.makeCompressed();

  k_to_a_ = offsets_in(K, A_);
  d_to_a_ = D != nullptr ? offsets_in(*D, A_) : std::vector<int>{};
  diagonal_.clear();
  for (Eigen::Index i = 0; i < n; ++i) diagonal_.push_back(offset_of(A_, i, i));
  fixed_entries_.clear();
  for (Eigen::Index col = 0; col < n; ++col)
    for (SpMat::InnerIterator it(A_, col); it; ++it)
      if (it.row() != it.col() && (free_[it.row()] == 0.0 || free_[it.col()] == 0.0))
        fixed_entries_.push_back(static_cast<int>(&it.valueRef() - A_.valuePtr()));

  k_outer_ = copy_indices(K.outerIndexPtr(), K.outerSize() + 1);
  k_inner_ = copy_indices(K.innerIndexPtr(), K.nonZeros());
  d_outer_.clear();
  d_inner_.clear();
  if (D != nullptr) {
    d_outer_ = copy_indices(D->outerIndexPtr(), D->outerSize() + 1);
    d_inner_ = copy_indices(D->innerIndexPtr(), D->nonZeros());
  }
}

bool ImplicitSystemMatrix::patterns_unchanged(const SpMat& K, const SpMat* D) const {
  return same_indices(K, k_outer_, k_inner_) &&
         (D == nullptr || same_indices(*D, d_outer_, d_inner_));
}

void ImplicitSystemMatrix::fill(double h, const SpMat& K, const SpMat* D) {
  double* a = A_.valuePtr();
  std::fill(a, a + A_.nonZeros(), 0.0);
  // A = M - h D - h^2 K
  const double* k = K.valuePtr();
  for (std::size_t e = 0; e < k_to_a_.size(); ++e) a[k_to_a_[e]] -= h * h * k[e];
  if (D != nullptr) {
    const double* d = D->valuePtr();
    for (std::size_t e = 0; e < d_to_a_.size(); ++e) a[d_to_a_[e]] -= h * d[e];
  }
  for (std::size_t i = 0; i < diagonal_.size(); ++i) {
    // Fixed DOFs: identity row and column.
    if (free_[static_cast<Eigen::Index>(i)] == 0.0) {
      a[diagonal_[i]] = 1.0;
    } else {
      a[diagonal_[i]] += mass_[static_cast<Eigen::Index>(i)];
    }
  }
  for (int e : fixed_entries_) a[e] = 0.0;
}

void LinearizedImplicitEuler::build_system_pattern() {
  K_.makeCompressed();
  if (damping_) D_.makeCompressed();
  A_.build(K_, damping_ ? &D_ : nullptr, system_->inverse_mass());
  const SpMat& A = A_.matrix();

  // The factorizations' symbolic analysis, once for the pattern.
  if (options_.solver == LinearSolver::ic) incomplete_.analyze(A);
  if (options_.solver == LinearSolver::mg) multigrid_.build(rest_, A, free_);
  if (options_.solver == LinearSolver::cholmod || options_.solver == LinearSolver::factor_pcg ||
      options_.fallback) {
    cholesky_.analyze(A);
    factorization_cost_ =
        factorization_iterations(cholesky_.factorization_flops(), cholesky_.factor_entries(),
                                 static_cast<double>(A.nonZeros()));
  }
  factor_valid_ = false;
  direct_steps_left_ = 0;
  direct_run_ = 1;
}

void LinearizedImplicitEuler::apply_matrix_free(double h, CRef p, VRef out) {
  // q = S p (S zeroes the fixed DOFs); out = S (M q - h D q - h^2 K q) + (I - S) p
  q_ = free_.cwiseProduct(p);
  system_->apply_stiffness(t_, x_, v_, kind_, q_, kq_);
  out = mass_.cwiseProduct(q_) - h * h * kq_;
  if (damping_) {
    symmetric_product(D_, q_, dq_);
    out -= h * dq_;
  }
  out = (free_.array() > 0.0).select(out, p);
}

bool LinearizedImplicitEuler::prepare_preconditioner(StepStats& stats) {
  if (options_.matrix_free) return true;  // set once in init()
  const double* a = A_.matrix().valuePtr();
  const std::vector<int>& diagonal = A_.diagonal();
  for (std::size_t i = 0; i < diagonal.size(); ++i) {
    const double aii = a[diagonal[i]];
    if (!(aii > 0.0)) {
      stats.message = fmt::format(
          "{}: the system matrix is not positive definite (diagonal entry {} is {:.3g}); use "
          "definite=true or a smaller h",
          info_.name, i, aii);
      return false;
    }
    if (options_.jacobi) inverse_diagonal_[static_cast<Eigen::Index>(i)] = 1.0 / aii;
  }
  return true;
}

StepStatus LinearizedImplicitEuler::step(const Problem& p, double t, double h, Vec& y,
                                         StepStats& stats) {
  const MechanicalSystem& m = *p.mechanical();
  system_ = &m;
  t_ = t;
  m.split(y, x_, v_);
  m.force(t, x_, v_, f_);
  if (!options_.matrix_free) {
    m.force_jacobians(t, x_, v_, &K_, damping_ ? &D_ : nullptr, kind_);
    // A problem that rebuilt its matrices with another pattern gets new maps (this allocates;
    // problems that refill in place, like the spring network, never take this branch).
    if (!A_.patterns_unchanged(K_, damping_ ? &D_ : nullptr)) build_system_pattern();
    A_.fill(h, K_, damping_ ? &D_ : nullptr);
    symmetric_product(K_, v_, kv_);
  } else {
    if (damping_) m.force_jacobians(t, x_, v_, nullptr, &D_, kind_);
    m.apply_stiffness(t, x_, v_, kind_, v_, kv_);
  }
  // b = h (f + h K v), zero on the fixed DOFs
  b_ = h * free_.cwiseProduct(f_ + h * kv_);
  if (!b_.allFinite()) {
    stats.message = fmt::format("{}: non-finite force at t = {:g}", info_.name, t);
    return StepStatus::diverged;
  }
  if (!prepare_preconditioner(stats)) return StepStatus::linear_solve_failed;
  // auto: Jacobi CG where its iterations are bounded below what a step of the chosen solver
  // costs (kAutoJacobiIterations).
  step_solver_ = options_.solver;
  if (requested_solver_ == LinearSolver::automatic && !options_.matrix_free && options_.jacobi &&
      jacobi_cg_iteration_bound(A_.matrix(), options_.tol) <= kAutoJacobiIterations) {
    step_solver_ = LinearSolver::jacobi;
    ++jacobi_steps_;
  }

  if (const StepStatus status = solve_system(h, stats); status != StepStatus::ok) return status;
  // v+ = v + dv, x+ = x + h v+
  v_ += dv_;
  x_ += h * v_;
  if (!x_.allFinite() || !v_.allFinite()) {
    stats.message = fmt::format("{}: non-finite state at t = {:g}", info_.name, t + h);
    return StepStatus::diverged;
  }
  m.join(x_, v_, y);
  return StepStatus::ok;
}

StepStatus LinearizedImplicitEuler::cg_status(const CgResult& cg, StepStats& stats) const {
  switch (cg.outcome) {
    case CgResult::Outcome::converged:
      return StepStatus::ok;
    case CgResult::Outcome::max_iterations:
      stats.message = fmt::format(
          "{}: CG did not converge in {} iterations (relative residual {:.3g} > cg_tol {:.3g})",
          info_.name, cg.iterations, cg.relative_residual, options_.tol);
      return StepStatus::linear_solve_failed;
    case CgResult::Outcome::not_positive_definite:
      stats.message = fmt::format(
          "{}: CG found p^T A p = {:.3g} <= 0 at iteration {}: the system matrix is not "
          "positive definite; use definite=true or a smaller h",
          info_.name, cg.curvature, cg.iterations);
      return StepStatus::linear_solve_failed;
  }
  return StepStatus::linear_solve_failed;
}

StepStatus LinearizedImplicitEuler::solve_directly(StepStats& stats) {
  ++stats.factorizations;
  ++stats.linear_solves;
  if (!cholesky_.factorize(A_.matrix())) {
    factor_valid_ = false;
    stats.message = fmt::format(
        "{}: the system matrix is not positive definite (CHOLMOD's factorization failed at "
        "column {}); use definite=true or a smaller h",
        info_.name, cholesky_.failed_column());
    return StepStatus::linear_solve_failed;
  }
  cholesky_.solve(b_, dv_);
  stats.last_residual = 0.0;
  factor_valid_ = true;
  refactor_due_ = false;
  cost_since_factorization_ = factorization_cost_ + 1.0;
  steps_since_factorization_ = 1;
  return StepStatus::ok;
}

void LinearizedImplicitEuler::schedule_refactorization(long iterations) {
  cost_since_factorization_ += static_cast<double>(iterations);
  ++steps_since_factorization_;
  // Refactorizing before the next step pays when this step cost more than the average step
  // since the factorization: with iterations that grow as A drifts from the factored matrix,
  // this keeps the average cost a step near its minimum over the refactorization interval.
  const double average =
      cost_since_factorization_ / static_cast<double>(steps_since_factorization_);
  refactor_due_ = options_.refactor_iterations > 0 ? iterations > options_.refactor_iterations
                                                   : static_cast<double>(iterations) > average;
}

long LinearizedImplicitEuler::cut_iterations() const {
  return std::max(1L, std::lround(factorization_cost_));
}

std::vector<std::pair<std::string, std::string>> LinearizedImplicitEuler::resolved_options() const {
  std::vector<std::pair<std::string, std::string>> resolved{
      {"solver", solver_name(options_.solver)}};
  if (requested_solver_ == LinearSolver::automatic)
    resolved.emplace_back("jacobi_steps", std::to_string(jacobi_steps_));
  return resolved;
}

StepStatus LinearizedImplicitEuler::solve_system(double h, StepStats& stats) {
  const LinearSolver solver = step_solver_;
  if (solver == LinearSolver::factor_pcg && direct_steps_left_ > 0) {
    --direct_steps_left_;
    return solve_directly(stats);
  }
  if (solver == LinearSolver::cholmod ||
      (solver == LinearSolver::factor_pcg && (!factor_valid_ || refactor_due_)))
    return solve_directly(stats);

  auto apply_A = [&](CRef q, VRef out) { symmetric_product(A_.matrix(), q, out); };
  CgResult cg;
  if (solver == LinearSolver::jacobi && options_.matrix_free) {
    cg = preconditioned_cg([&](CRef q, VRef out) { apply_matrix_free(h, q, out); },
                           inverse_diagonal_, b_, dv_, options_.tol, options_.max_iterations, cg_);
  } else if (solver == LinearSolver::jacobi) {
    cg = preconditioned_cg(apply_A, inverse_diagonal_, b_, dv_, options_.tol,
                           options_.max_iterations, cg_);
  } else {
    if (solver == LinearSolver::ic) {
      ++stats.factorizations;
      if (!incomplete_.factorize(A_.matrix())) {
        stats.message = fmt::format(
            "{}: the incomplete Cholesky factorization found no positive pivots even on A + "
            "1e3 diag(A)",
            info_.name);
        return StepStatus::linear_solve_failed;
      }
    }
    if (solver == LinearSolver::mg) {
      ++stats.factorizations;  // the coarsest level's
      if (!multigrid_.setup(A_.matrix())) {
        stats.message = fmt::format(
            "{}: the system matrix is not positive definite (a diagonal block or the coarsest "
            "multigrid level has no Cholesky factor); use definite=true or a smaller h",
            info_.name);
        return StepStatus::linear_solve_failed;
      }
    }
    auto apply_P = [&](CRef r, VRef z) {
      if (solver == LinearSolver::ic) {
        incomplete_.solve(r, z);
      } else if (solver == LinearSolver::mg) {
        multigrid_.apply(r, z);
      } else {
        cholesky_.solve(r, z);
      }
      return cg_kernels::dot(r, z);
    };
    // factor-pcg: past the factorization's cost the old factor has lost against a new one
    // (unless refactor_iter fixes the schedule).
    const long cap = solver == LinearSolver::factor_pcg && options_.refactor_iterations == 0
                         ? std::min(options_.max_iterations, cut_iterations())
                         : options_.max_iterations;
    cg = preconditioned_cg_with(apply_A, apply_P, b_, dv_, options_.tol, cap, cg_);
    if (solver == LinearSolver::factor_pcg && cg.outcome == CgResult::Outcome::max_iterations &&
        cap < options_.max_iterations) {
      // Cut short: this step by a new factor, the next direct_run_ steps too, and a longer run
      // after the next cut (the old factors keep losing while A moves this fast).
      stats.linear_iterations += cg.iterations;
      direct_steps_left_ = direct_run_;
      direct_run_ = std::min(2 * direct_run_, kMaxDirectRun);
      return solve_directly(stats);
    }
  }
  ++stats.linear_solves;
  stats.linear_iterations += cg.iterations;
  stats.last_residual = cg.relative_residual;
  if (cg.outcome == CgResult::Outcome::converged) {
    if (solver == LinearSolver::factor_pcg) {
      schedule_refactorization(cg.iterations);
      direct_run_ = 1;  // the old factor won: try it again right after the next refactorization
    }
    return StepStatus::ok;
  }
  // A CG at its cap is redone directly; an indefinite A would fail the factorization too.
  if (cg.outcome != CgResult::Outcome::max_iterations || !options_.fallback ||
      !cholesky_.analyzed())
    return cg_status(cg, stats);
  ++stats.solver_fallbacks;
  const StepStatus direct = solve_directly(stats);
  if (direct != StepStatus::ok)
    stats.message += fmt::format(
        " (after CG reached its cap of {} iterations at relative "
        "residual {:.3g})",
        cg.iterations, cg.relative_residual);
  return direct;
}

}  // namespace odestudy
