// The linearized implicit velocity step shared by implicit-euler-cg and baraff-witkin, and the
// preconditioned conjugate-gradient solver both use.
//
// Both methods take one Newton step of implicit Euler in the velocity change dv = v+ - v:
//
//   (M - c h D - h^2 K) dv = h (f(x, v) + h K v),   v+ = v + dv,   x+ = x + h v+
//
// with c = 0 (the notes' "Implizite Integration": damping explicit; the notes' form
// (M - h^2 K) v+ = M v + h f is the same equation for v+ = v + dv) or c = 1 (Baraff & Witkin
// 1998: damping implicit too). K is the notes' symmetric stiffness, Stiffness::spring_definite
// (option definite=true: -K positive semi-definite, so A = M - c h D - h^2 K is symmetric
// positive definite, since -D is too) or Stiffness::spring (definite=false: A may be
// indefinite for compressed springs). Multiplying the equation of motion by M is what makes A
// symmetric, so CG applies; the exact K with its non-symmetric damper terms is never used.
//
// Fixed (pinned) DOFs, inverse mass 0, are taken out of the system: their rows and columns of
// A become those of the identity and their right-hand side 0, so dv = 0 there and the free
// block is exactly the system of the free DOFs (the filter of Baraff & Witkin, section 5,
// applied to the matrix once per step instead of to every CG vector).
//
// The linear solver is an option (LinearSolver below): CG preconditioned by Jacobi, by IC(0)
// of this step's A, by the CHOLMOD factor of an earlier step's A or by a geometric multigrid
// V-cycle (multigrid.hpp), or CHOLMOD's direct solve each step (sparse_cholesky.hpp); the
// pattern's symbolic analysis is done once in init(). A CG that reaches its cap is redone by
// the direct solve (counted as a fallback); the step fails only when that fails too (A not
// positive definite).
//
// The CG is preconditioned CG as in Eigen's conjugate_gradient (the same recurrences and
// stopping rule |r| < cg_tol |b|, Jacobi preconditioner), written out here for two reasons:
// Eigen's allocates four vectors per solve (step() allocates nothing), and it keeps iterating
// when it meets p^T A p <= 0, whereas this one stops and reports that A is not positive
// definite. The solve starts from dv = 0. Assembled, A is refilled in place every step into a
// pattern built in init() (the union of K's, D's and the diagonal); matrix-free, K p comes
// from MechanicalSystem::apply_stiffness, D is assembled (when c = 1 and the force is velocity
// dependent) and the Jacobi preconditioner is the diagonal of M, since diag(K) is not known
// without assembly.
//
// References: lecture "Feder-Masse-Systeme" (implicit Euler, stiffness matrix); D. Baraff and
// A. Witkin, "Large steps in cloth simulation", SIGGRAPH 1998; Y. Saad, "Iterative Methods for
// Sparse Linear Systems", 2nd ed., algorithm 9.1 (preconditioned CG).
#pragma once

#include <cmath>
#include <optional>
#include <vector>

#include "odestudy/integrators/integrator.hpp"
#include "odestudy/integrators/multigrid.hpp"
#include "odestudy/integrators/sparse_cholesky.hpp"
#include "odestudy/problems/network/parallel.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {

// out = A q for a symmetric A stored column-major (A, K and D of these methods), computed as
// A^T q: every entry of out is one column's dot product with q, a gather, so Eigen splits the
// rows between the kernel_threads() (problems/network/parallel.hpp) with no write conflict and a
// fixed summation order (the same result on any number of threads), where the column-major A q
// would scatter.
inline void symmetric_product(const SpMat& A, CRef q, VRef out) {
  out.noalias() = A.transpose() * q;
}

// The vector operations of one CG iteration, fused so that each pass reads its vectors once,
// and run on kernel_threads() for long vectors. Every reduction sums kCgBlocks fixed blocks
// and then adds the block sums in order, so the result is bitwise the same on any number of
// threads (and the same whether or not the loop is parallel).
namespace cg_kernels {
inline constexpr Eigen::Index kCgBlocks = 64;
double dot(CRef a, CRef b);
// x += alpha p and r -= alpha Ap; returns |r|^2.
double update_solution(double alpha, CRef p, CRef Ap, VRef x, VRef r);
// z = d .* r; returns r . z.
double precondition(CRef d, CRef r, VRef z);
// p = z + beta p.
void update_direction(double beta, CRef z, VRef p);
}  // namespace cg_kernels

// Scratch vectors of preconditioned_cg, sized once.
struct CgWorkspace {
  Vec r, z, p, Ap;
  void resize(Eigen::Index n) {
    r.resize(n);
    z.resize(n);
    p.resize(n);
    Ap.resize(n);
  }
};

struct CgResult {
  enum class Outcome { converged, max_iterations, not_positive_definite };
  Outcome outcome = Outcome::converged;
  long iterations = 0;             // products with A
  double relative_residual = 1.0;  // |r| / |b| of the recursive residual
  double curvature = 0.0;          // p^T A p, when it was found <= 0
};

// Solves A x = b for symmetric positive definite A, given as apply_A(p, out): out = A p, from
// x = 0, with the SPD preconditioner given as apply_P(r, z): z = P^-1 r, returning r . z.
// Stops when |r| < tol |b|, after max_iterations products, or at the first p^T A p <= 0 (A not
// positive definite).
template <class ApplyA, class ApplyP>
CgResult preconditioned_cg_with(const ApplyA& apply_A, const ApplyP& apply_P, CRef b, VRef x,
                                double tol, long max_iterations, CgWorkspace& w) {
  CgResult result;
  x.setZero();
  const double b_norm2 = b.squaredNorm();
  if (b_norm2 == 0.0) {
    result.relative_residual = 0.0;
    return result;
  }
  // Iterate on the system scaled to |b| = 1 (CG is linear in b): a state that has decayed to
  // 1e-156 must not underflow p^T A p to zero and look indefinite.
  const double b_norm = std::sqrt(b_norm2);
  const double threshold = tol * tol;
  w.r = b / b_norm;               // r = b - A x, x = 0
  double rz = apply_P(w.r, w.z);  // z = P^-1 r
  w.p = w.z;                      // first search direction
  auto finish = [&](CgResult::Outcome outcome) {
    x *= b_norm;
    result.outcome = outcome;
    return result;
  };
  // One iteration; an outcome when it ends the solve.
  auto iterate = [&]() -> std::optional<CgResult::Outcome> {
    apply_A(w.p, w.Ap);  // Ap = A p, the bottleneck
    ++result.iterations;
    const double pAp = cg_kernels::dot(w.p, w.Ap);
    if (!(pAp > 0.0)) {  // A p has no positive curvature along p
      result.curvature = pAp;
      return CgResult::Outcome::not_positive_definite;
    }
    const double alpha = rz / pAp;  // step length along p
    const double r_norm2 = cg_kernels::update_solution(alpha, w.p, w.Ap, x, w.r);
    result.relative_residual = std::sqrt(r_norm2);
    if (r_norm2 < threshold) return CgResult::Outcome::converged;
    const double rz_new = apply_P(w.r, w.z);
    cg_kernels::update_direction(rz_new / rz, w.z, w.p);  // beta = r+.z+ / r.z
    rz = rz_new;
    return std::nullopt;
  };
  while (result.iterations < max_iterations) {
    std::optional<CgResult::Outcome> outcome;
    with_chosen_threads(TimedKernel::cg_iteration, static_cast<std::size_t>(b.size()),
                        [&] { outcome = iterate(); });
    if (outcome) return finish(*outcome);
  }
  return finish(CgResult::Outcome::max_iterations);
}

// The same with the Jacobi preconditioner P^-1 = diag(inverse_diagonal).
template <class ApplyA>
CgResult preconditioned_cg(const ApplyA& apply_A, CRef inverse_diagonal, CRef b, VRef x, double tol,
                           long max_iterations, CgWorkspace& w) {
  return preconditioned_cg_with(
      apply_A, [&](CRef r, VRef z) { return cg_kernels::precondition(inverse_diagonal, r, z); }, b,
      x, tol, max_iterations, w);
}

// How A dv = b is solved (see "Linear solvers" in the README):
//   jacobi      Jacobi-preconditioned CG (matrix-free possible);
//   ic          CG preconditioned by IC(0) of this step's A (sparse_cholesky.hpp);
//   cholmod     CHOLMOD's supernodal Cholesky of this step's A, one direct solve;
//   factor_pcg  CG preconditioned by the CHOLMOD factor of an earlier step's A; refactorized
//               when a step's iterations exceed the average cost a step since the last
//               factorization (in units of one CG iteration, the factorization counted by its
//               cost, factorization_iterations() below), or a fixed count refactor_iter; a fresh
//               factor solves directly. Without refactor_iter, a CG that reaches the
//               factorization's cost is cut short and the step solved by a new factor (it can
//               no longer beat a refactorization), and the steps after such a cut refactorize
//               without trying the CG, for twice as many steps after each further cut (1, 2,
//               4, ... up to kMaxDirectRun): then a step costs at most one refactorization
//               plus the cut CG's share, where the old factor is a poor preconditioner.
//   mg          CG preconditioned by one V-cycle of geometric multigrid on the rest
//               configuration (multigrid.hpp), its Galerkin coarse operators refilled from this
//               step's A;
//   automatic   on a network whose rest positions span a plane (the cloth): ic for systems of
//               fewer than kAutoIcDofs unknowns, mg from there (the crossover measured by
//               bench_solvers); on a network spanning three directions (a soft body): ic
//               (chosen_solver below); and on any step whose A bounds Jacobi CG's iterations
//               by kAutoJacobiIterations, Jacobi CG (the explicit methods' step sizes).
enum class LinearSolver { jacobi, ic, cholmod, factor_pcg, mg, automatic };

// solver=auto's crossover: IC(0) CG below this many unknowns, multigrid CG from there.
// Measured by bench_solvers side by side (baraff-witkin, default cloth falling at h = 1/60;
// README, "Linear solvers"): mg was faster than ic and cholmod at every size it ran, n = 32
// (the smallest, 3 * 32^2 unknowns) to 256; below n = 32 it was not measured there, and ic
// stays (the quiet runs of reports/performance.md had it at half cholmod's time at n = 32).
// Before mg existed, the crossover was ic to cholmod at 3 * 120^2.
// On a soft body (a network spanning three directions) mg was measured slower than ic (60
// steps of the default soft body at spacing 0.08, 17445 unknowns: ic 9.4 s, mg 14.4 s, cholmod
// 56.8 s; README, "Linear solvers"), so auto keeps ic there at any size.
inline constexpr Eigen::Index kAutoIcDofs = 3 * 32 * 32;
// A step whose Jacobi-preconditioned CG provably needs at most this many iterations
// (jacobi_cg_iteration_bound) is solved by Jacobi CG under auto, whatever the size: at the
// explicit methods' step sizes A is close to M and one step of ic or mg (a factorization or a
// hierarchy's Galerkin products, then its iterations) costs more. Measured on the default
// cloth's fall with implicit-euler-cg (100 steps, loaded machine): a Jacobi iteration 0.1 ms at
// n = 32 over about 3 ms of assembly a step; an mg step 9.9 to 15.9 ms from h = 1e-4 to 6.4e-3,
// i.e. 70 to 130 Jacobi iterations; ic 4.4 ms against Jacobi's 2.0 at h = 1e-4 (5 iterations).
// The bound overestimates the iterations, so the limit is below those crossovers.
inline constexpr double kAutoJacobiIterations = 50.0;
// An upper bound on the iterations Jacobi-preconditioned CG needs on the symmetric A to reduce
// its residual by `tol`, from Gershgorin's theorem: the eigenvalues of diag(A)^-1 A lie within
// r = max_i sum_(j != i) |a_ij| / a_ii of 1, so for r < 1 A is positive definite and the
// preconditioned condition number kappa <= (1 + r) / (1 - r); CG's bound 2 rho^k with rho =
// (sqrt kappa - 1) / (sqrt kappa + 1) on the A-norm error of the scaled system, times sqrt
// kappa for its residual and sqrt(max a_ii / min a_ii) for the unscaled residual |r| / |b| that
// the CG tests, gives k = ln(2 sqrt kappa sqrt(max a_ii / min a_ii) / tol) / ln(1 / rho).
// Infinity where r >= 1 (no bound) or a diagonal entry is not positive.
double jacobi_cg_iteration_bound(const SpMat& A, double tol);
// The solver that `requested` runs on a system of `dofs` unknowns whose particles' positions
// at init() span `dimensions` directions (spanned_dimensions in multigrid.hpp; automatic
// resolved).
LinearSolver chosen_solver(LinearSolver requested, double dofs, int dimensions);
// The option's name of a solver ("jacobi", "ic", "cholmod", "factor-pcg", "mg", "auto").
const char* solver_name(LinearSolver solver);
// factor-pcg: the longest run of steps that refactorize without trying the CG.
inline constexpr long kMaxDirectRun = 64;

struct LinearSolveOptions {
  bool definite = true;  // K = spring_definite (else spring)
  double tol = 1e-8;     // relative residual |r| / |b|
  long max_iterations = 1000;
  bool matrix_free = false;
  bool jacobi = true;  // Jacobi preconditioner (else none), for solver jacobi
  LinearSolver solver = LinearSolver::automatic;
  // A CG solve that reaches max_iterations is redone by CHOLMOD (the pattern is analyzed in
  // init() when this is on, for every assembled solver).
  bool fallback = true;
  long refactor_iterations = 0;  // factor_pcg: refactorize above this many; 0: automatic
};

// The options both methods take: definite, cg_tol, cg_max_iter, matrix_free, preconditioner,
// solver, fallback, refactor_iter. Throws InvalidParameter for matrix_free with a solver
// that needs the assembled matrix.
std::vector<ParameterSpec> linear_solve_option_specs();
LinearSolveOptions linear_solve_options(const Parameters& options);

// Estimated bytes of LinearizedImplicitEuler's storage on a spring network: vectors, K, D, A
// and their maps, and the factor the options need (CHOLMOD's entries from kFactorFill below,
// with its temporaries; IC(0): A's lower triangle; mg: kMultigridEntryBytes below).
double linearized_implicit_bytes(const NetworkSize& size, LinearSolveOptions options);
// CHOLMOD's factor of A on a grid cloth holds about kFactorFill dofs log2(particles) entries
// (nested-dissection fill of a 2D grid grows as N log N): its symbolic analysis gives 11.1,
// 13.5, 14.7, 18.6 and 18.3 times dofs log2(particles) at n = 16, 32, 64, 128 and 256, so 20
// bounds them (tests/test_linear_solvers.cpp checks it at n = 16 ... 64).
inline constexpr double kFactorFill = 20.0;
// mg's hierarchy (GeometricMultigrid::bytes: T = A P, the coarse operators, P and P^T, the
// levels' vectors and block inverses, the coarsest factor) in bytes an entry of K: measured
// 26 on the cloth (n = 24, 64: 4 weights at most in a row of P) and 44 to 45 on the soft body
// (spacing 0.12, 0.08: 8 weights, a wider T); 48 bounds both within a factor 2
// (tests/test_multigrid.cpp checks it).
inline constexpr double kMultigridEntryBytes = 48.0;
// factor-pcg's price of a refactorization in CG iterations (a solve with L and L^T, 2 flops
// an entry each, and a product with A): CHOLMOD's supernodal factorization runs its flops
// (dense BLAS-3 updates) faster than a solve runs its (memory-bound triangular sweeps), the
// more so the larger its supernodes, that is the more flops an entry of the factor. Issue 15's
// quiet measurement on the cloth at h = 1/60 (OpenBLAS; factorization_flops() over the
// refactorization's time against 4 factor_entries() over a solve's) gives rate ratios 1.8,
// 3.2, 5.0, 7.4 at n = 32, 64, 128, 256, where the factor has 115, 196, 409, 607 flops an
// entry; the least-squares line through them, 0.75 + (flops an entry) / 92, is within 11%
// of each. So a refactorization is priced at about 14 to 21 iterations there (the measured
// time ratios of a refactorization to a solve are 16, 15, 19, 19), not the 25 to 142 that
// its flops alone would say.
double factorization_iterations(double flops, double factor_entries, double a_entries);

// A = M - c h D - h^2 K (c = 1 when D is given, else 0) with the rows and columns of the fixed
// DOFs (inverse mass 0) those of the identity, on a pattern built once (the union of K's,
// D's and the diagonal) and refilled in place: the matrix of the linearized implicit step
// and, with h = CVODE's gamma, the preconditioner of CVODE's Newton systems (cvode.cpp).
class ImplicitSystemMatrix {
 public:
  // The pattern and the maps of K's and D's entries into it (D null: no damping term);
  // inverse_mass per DOF, 0 on fixed ones. Allocates.
  void build(const SpMat& K, const SpMat* D, const Vec& inverse_mass);
  bool built() const { return A_.rows() > 0; }
  // Do K and D still have the index arrays the maps were built from?
  bool patterns_unchanged(const SpMat& K, const SpMat* D) const;
  // A's values for this h from K and D (D as in build()); no allocation.
  void fill(double h, const SpMat& K, const SpMat* D);
  const SpMat& matrix() const { return A_; }
  // The value offsets of A's diagonal entries.
  const std::vector<int>& diagonal() const { return diagonal_; }

 private:
  SpMat A_;
  Vec mass_;  // per DOF, 0 on fixed DOFs
  Vec free_;  // 1 on free DOFs, 0 on fixed ones
  // Value offsets into A_ of K's and D's entries and of the diagonal; the off-diagonal
  // entries of A_ in a fixed row or column.
  std::vector<int> k_to_a_, d_to_a_, diagonal_, fixed_entries_;
  // K's and D's index arrays when the maps were built.
  std::vector<int> k_outer_, k_inner_, d_outer_, d_inner_;
};

// One linearized implicit Euler step, with damping explicit or implicit (see above).
class LinearizedImplicitEuler final : public Integrator {
 public:
  LinearizedImplicitEuler(const MethodInfo& info, bool implicit_damping,
                          LinearSolveOptions options);

  const MethodInfo& info() const override { return info_; }
  std::optional<std::string> not_applicable(const Problem& p) const override;
  void init(const Problem& p, double t0, const Vec& y0) override;
  // The solver the last init() chose (solver=auto resolved by the system's size).
  LinearSolver solver() const { return options_.solver; }
  // The solver, and under auto the steps solved by Jacobi CG (kAutoJacobiIterations).
  std::vector<std::pair<std::string, std::string>> resolved_options() const override;
  [[nodiscard]] StepStatus step(const Problem& p, double t, double h, Vec& y,
                                StepStats& stats) override;

 private:
  // A's pattern and the solvers' symbolic analysis of it.
  void build_system_pattern();
  // out = A p without assembling A.
  void apply_matrix_free(double h, CRef p, VRef out);
  // inverse_diagonal_ for the preconditioner; false (and a message) if diag(A) has an entry
  // <= 0, which proves A is not positive definite.
  bool prepare_preconditioner(StepStats& stats);
  // dv_ = A^-1 b_ by the chosen solver, with the fallback; the counters go to stats.
  StepStatus solve_system(double h, StepStats& stats);
  // dv_ = A^-1 b_ by a fresh CHOLMOD factorization of A_.
  StepStatus solve_directly(StepStats& stats);
  // The CG result as a step status and message.
  StepStatus cg_status(const CgResult& cg, StepStats& stats) const;
  // factor_pcg: after a step that took `iterations` CG iterations with the old factor.
  void schedule_refactorization(long iterations);
  // factor_pcg: a CG that reached this many iterations costs more than a refactorization.
  long cut_iterations() const;

  const MethodInfo& info_;
  bool implicit_damping_;
  LinearSolver requested_solver_;                    // as given (automatic before init() chose)
  LinearSolveOptions options_;                       // with the chosen solver
  LinearSolver step_solver_ = LinearSolver::jacobi;  // this step's: options_.solver or jacobi
  long jacobi_steps_ = 0;  // auto: steps since init() that Jacobi CG solved
  Stiffness kind_;

  const MechanicalSystem* system_ = nullptr;
  double t_ = 0.0;        // the state at which matrix-free products are taken
  bool damping_ = false;  // is D part of A?
  Vec x_, v_, f_, kv_, b_, dv_;
  Vec mass_;  // per DOF, 0 on fixed DOFs
  Vec free_;  // 1 on free DOFs, 0 on fixed ones
  Vec inverse_diagonal_;
  Vec q_, kq_, dq_;  // matrix-free scratch
  SpMat K_, D_;
  ImplicitSystemMatrix A_;
  CgWorkspace cg_;
  SparseCholesky cholesky_;
  IncompleteCholesky incomplete_;
  GeometricMultigrid multigrid_;
  Vec rest_;  // mg: the positions at init(), the multigrid's coordinates
  // factor_pcg: is cholesky_ a factorization of some earlier A, is a new one due, and the
  // cost since it was made (in CG iterations: its flops, then each step's iterations).
  bool factor_valid_ = false;
  bool refactor_due_ = false;
  double factorization_cost_ = 0.0;
  double cost_since_factorization_ = 0.0;
  long steps_since_factorization_ = 0;
  // factor_pcg: steps left to refactorize without the CG, and the length of the next such run.
  long direct_steps_left_ = 0;
  long direct_run_ = 1;
};

}  // namespace odestudy
