// CVODE (SUNDIALS 6.4): variable-step, variable-order linear multistep methods in Nordsieck
// form. References: Hindmarsh et al., "SUNDIALS: Suite of nonlinear and differential/algebraic
// equation solvers", ACM TOMS 31(3), 2005; the CVODE User Guide v6.4.1; Byrne and Hindmarsh,
// ACM TOMS 1(1), 1975.
//
// cvode-bdf: backward differentiation formulas of order q = 1..5,
//   sum_{j=0..q} alpha_j y_{n-j} = h beta_0 f(t_n, y_n),
// solved by a modified Newton iteration with the matrix I - gamma J, gamma = h beta_0.
// BDF1 and BDF2 are A-stable; BDF3, 4, 5 are A(alpha)-stable with alpha = 86.0, 73.4 and 51.8
// degrees. Lightly damped oscillations (eigenvalues near the imaginary axis, the mass-spring
// case) are therefore unstable for the high orders at large h*omega: stability-limit detection
// (CVodeSetStabLimDet) is switched on and lowers the order when it sees that.
//
// cvode-adams: Adams-Moulton of order q = 1..12,
//   y_n = y_{n-1} + h sum_{j=0..q-1} beta_j f(t_{n-j}, y_{n-j}),
// with bounded stability regions: for non-stiff problems. Its nonlinear solver is Newton with
// the same linear solvers as BDF by default (robust on moderately stiff springs), or the
// classical fixed-point (functional) iteration, which needs no Jacobian and no linear solves.
//
// Both control the local error in the weighted RMS norm with weights 1/(rtol |y_i| + atol);
// with atol = rtol that weighting is the mixed-max norm of the results (analysis/norms.hpp).
// The declared order is the maximum order; the attained accuracy follows the tolerances.
//
// Preconditioner (option preconditioner=cholmod, with linear_solver=spgmr): for a mechanical
// system y = [x; v], J = [[0, I], [W K, W D]] (W = M^-1, 0 on fixed DOFs), the Newton system
// (I - gamma J) [z_x; z_v] = [r_x; r_v] reduces, by z_x = r_x + gamma z_v, to the velocity block
//   (M - gamma D - gamma^2 K) z_v = M r_v + gamma K r_x      (free DOFs; z_v = r_v on fixed ones)
// the matrix of the linearized implicit step with h = gamma (linearized_implicit.hpp). With K
// the notes' definite stiffness it is symmetric positive definite, and CHOLMOD factorizes it
// (sparse_cholesky.hpp) in the preconditioner's setup. The solve is exact for a linear
// spring without transverse terms; on the cloth the dropped terms (the dampers' position
// derivatives above all) enter the velocity rows multiplied by gamma W, and GMRES still
// iterates: on the default cloth over 1 s, 12.7 iterations a Newton iteration against 23.6
// without at rtol 1e-2 (half the time), 9.1 against 17.4 with 30000 N/m springs at rtol 1e-3;
// KLU's direct solve remains the faster choice on the cloth (README, "Linear solvers").
// K and D are evaluated at every setup (schur_setup below).
#include "odestudy/integrators/sundials/cvode.hpp"

#include <cvode/cvode.h>
#include <cvode/cvode_ls.h>
#include <fmt/format.h>
#include <sundials/sundials_iterative.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <sunlinsol/sunlinsol_pcg.h>
#include <sunlinsol/sunlinsol_spgmr.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunmatrix/sunmatrix_sparse.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <stdexcept>
#include <vector>

#include "odestudy/integrators/linearized_implicit.hpp"
#include "odestudy/integrators/sparse_cholesky.hpp"
#include "odestudy/integrators/sundials/sundials_support.hpp"

namespace odestudy {

namespace sun = odestudy::sundials;

std::string_view linear_solver_name(CvodeLinearSolver s) {
  switch (s) {
    case CvodeLinearSolver::dense:
      return "dense";
    case CvodeLinearSolver::klu:
      return "klu";
    case CvodeLinearSolver::spgmr:
      return "spgmr";
    case CvodeLinearSolver::pcg:
      return "pcg";
    case CvodeLinearSolver::none:
      return "none";
  }
  return "?";
}

CvodeLinearSolver auto_linear_solver(const Problem& p) {
  constexpr Eigen::Index dense_limit = 200;
  if (p.initial_state().size() <= dense_limit) return CvodeLinearSolver::dense;
  return p.has_jacobian() ? CvodeLinearSolver::klu : CvodeLinearSolver::spgmr;
}

namespace {

// The choices of the linear_solver option, in this order.
const std::vector<std::string> kLinearSolverChoices = {"auto", "dense", "klu", "spgmr", "pcg"};

std::optional<CvodeLinearSolver> parse_linear_solver(const std::string& name) {
  if (name == "dense") return CvodeLinearSolver::dense;
  if (name == "klu") return CvodeLinearSolver::klu;
  if (name == "spgmr") return CvodeLinearSolver::spgmr;
  if (name == "pcg") return CvodeLinearSolver::pcg;
  return std::nullopt;  // auto: decided per problem in init()
}

// Krylov subspace dimension for GMRES and CG: larger than CVODE's default 5, because the
// Newton matrices of stiff spring systems are unpreconditioned here.
constexpr int kKrylovDimension = 30;

// User data of every CVODE callback: the rhs binding plus what the Jacobian callbacks need.
struct Binding : sun::RhsBinding {
  SpMat jacobian;                  // J = df/dy from Problem::jacobian
  std::vector<int> pattern_outer;  // the pattern of the J last copied into the KLU matrix
  std::vector<int> pattern_inner;
  SUNLinearSolver klu = nullptr;  // refactored symbolically when that pattern changes
  // preconditioner=cholmod: K (definite), D, the velocity-block matrix and its factor.
  const MechanicalSystem* system = nullptr;
  bool damping = false;
  SpMat K, D;
  ImplicitSystemMatrix A;
  SparseCholesky cholesky;
  Vec x, v, rx, rv, b, zv;
  long factorizations = 0;
};

Binding& binding_of(void* user_data) {
  return static_cast<Binding&>(*static_cast<sun::RhsBinding*>(user_data));
}

// Dense path: J (sparse, from the problem) written into CVODE's column-major dense matrix.
int dense_jacobian(double t, N_Vector y, N_Vector /*fy*/, SUNMatrix A, void* user_data,
                   N_Vector /*tmp1*/, N_Vector /*tmp2*/, N_Vector /*tmp3*/) {
  Binding& b = binding_of(user_data);
  if (!b.problem->jacobian(t, sun::view(y), b.jacobian)) return -1;
  const auto n = static_cast<Eigen::Index>(SUNDenseMatrix_Rows(A));
  Eigen::Map<Eigen::MatrixXd> dense(SUNDenseMatrix_Data(A), n, n);
  dense.setZero();
  for (int k = 0; k < b.jacobian.outerSize(); ++k)
    for (SpMat::InnerIterator it(b.jacobian, k); it; ++it) dense(it.row(), it.col()) = it.value();
  return 0;
}

bool same_pattern(const SpMat& J, const std::vector<int>& outer, const std::vector<int>& inner) {
  const auto nnz = static_cast<std::size_t>(J.nonZeros());
  const auto cols = static_cast<std::size_t>(J.outerSize());
  return outer.size() == cols + 1 && inner.size() == nnz &&
         std::equal(outer.begin(), outer.end(), J.outerIndexPtr()) &&
         std::equal(inner.begin(), inner.end(), J.innerIndexPtr());
}

// KLU path: J copied into the CSC matrix with every diagonal entry stored (zero where J has
// none), so that CVODE forms I - gamma J in place. When J's pattern differs from the last one,
// the matrix grows if needed and KLU redoes its symbolic analysis; otherwise only values move.
int sparse_jacobian(double t, N_Vector y, N_Vector /*fy*/, SUNMatrix A, void* user_data,
                    N_Vector /*tmp1*/, N_Vector /*tmp2*/, N_Vector /*tmp3*/) {
  Binding& b = binding_of(user_data);
  SpMat& J = b.jacobian;
  if (!b.problem->jacobian(t, sun::view(y), J)) return -1;
  J.makeCompressed();
  const Eigen::Index n = J.outerSize();
  if (!same_pattern(J, b.pattern_outer, b.pattern_inner)) {
    b.pattern_outer.assign(J.outerIndexPtr(), J.outerIndexPtr() + n + 1);
    b.pattern_inner.assign(J.innerIndexPtr(), J.innerIndexPtr() + J.nonZeros());
    sunindextype nnz = 0;  // J's entries plus the missing diagonal ones
    for (Eigen::Index j = 0; j < n; ++j) {
      bool has_diagonal = false;
      for (SpMat::InnerIterator it(J, j); it; ++it) has_diagonal |= it.row() == j;
      nnz += J.outerIndexPtr()[j + 1] - J.outerIndexPtr()[j] + (has_diagonal ? 0 : 1);
    }
    if (SUNSparseMatrix_NNZ(A) < nnz && SUNSparseMatrix_Reallocate(A, nnz) != 0) return -1;
    if (b.klu != nullptr && SUNLinSol_KLUReInit(b.klu, A, nnz, SUNKLU_REINIT_PARTIAL) != 0)
      return -1;
  }
  sunindextype* column_start = SUNSparseMatrix_IndexPointers(A);
  sunindextype* row = SUNSparseMatrix_IndexValues(A);
  double* value = SUNSparseMatrix_Data(A);
  sunindextype k = 0;
  // Column j: J's entries in row order, with (j, j) inserted where J has no diagonal entry.
  for (Eigen::Index j = 0; j < n; ++j) {
    column_start[j] = k;
    bool diagonal_done = false;
    for (SpMat::InnerIterator it(J, j); it; ++it) {
      if (!diagonal_done && it.row() > j) {
        row[k] = j;
        value[k++] = 0.0;
        diagonal_done = true;
      }
      diagonal_done |= it.row() == j;
      row[k] = it.row();
      value[k++] = it.value();
    }
    if (!diagonal_done) {
      row[k] = j;
      value[k++] = 0.0;
    }
  }
  column_start[n] = k;
  return 0;
}

// Krylov path with the analytic Jacobian: J assembled once per Newton-matrix update ...
int jtimes_setup(double t, N_Vector y, N_Vector /*fy*/, void* user_data) {
  Binding& b = binding_of(user_data);
  return b.problem->jacobian(t, sun::view(y), b.jacobian) ? 0 : -1;
}

// ... and applied as Jv = J v in every Krylov iteration.
int jtimes(N_Vector v, N_Vector Jv, double /*t*/, N_Vector /*y*/, N_Vector /*fy*/, void* user_data,
           N_Vector /*tmp*/) {
  const Binding& b = binding_of(user_data);
  sun::view(Jv).noalias() = b.jacobian * sun::view(v);
  return 0;
}

// preconditioner=cholmod, setup: K and D at y, then M - gamma D - gamma^2 K factorized. K and
// D are evaluated at every setup, also when CVODE says the last ones may do (jok): on the
// cloth the stale ones cost more GMRES iterations than the evaluation (16 against 13 a Newton
// iteration on the default cloth at rtol 1e-3). 1 (recoverable) when the factorization fails:
// CVODE then retries with a smaller step.
int schur_setup(double t, N_Vector y, N_Vector /*fy*/, sunbooleantype /*jok*/, sunbooleantype* jcur,
                double gamma, void* user_data) {
  Binding& b = binding_of(user_data);
  const MechanicalSystem& m = *b.system;
  SpMat* D = b.damping ? &b.D : nullptr;
  m.split(sun::view(y), b.x, b.v);
  if (!m.force_jacobians(t, b.x, b.v, &b.K, D, Stiffness::spring_definite)) return -1;
  if (!b.A.built() || !b.A.patterns_unchanged(b.K, D)) {
    // The first setup, or a problem that rebuilt its matrices with another pattern.
    b.K.makeCompressed();
    if (D != nullptr) D->makeCompressed();
    b.A.build(b.K, D, m.inverse_mass());
    b.cholesky.analyze(b.A.matrix());
  }
  *jcur = SUNTRUE;
  b.A.fill(gamma, b.K, D);
  ++b.factorizations;
  return b.cholesky.factorize(b.A.matrix()) ? 0 : 1;
}

// preconditioner=cholmod, solve: z = (I - gamma J)^-1 r through the velocity block.
int schur_solve(double /*t*/, N_Vector /*y*/, N_Vector /*fy*/, N_Vector r, N_Vector z, double gamma,
                double /*delta*/, int /*lr*/, void* user_data) {
  Binding& b = binding_of(user_data);
  const MechanicalSystem& m = *b.system;
  const Vec& w = m.inverse_mass();
  m.split(sun::view(r), b.rx, b.rv);
  // b = M r_v + gamma K r_x on the free DOFs; on the fixed ones z_v = r_v, and their columns
  // of -gamma D - gamma^2 K (zero in the factorized matrix) move to the right-hand side.
  symmetric_product(b.K, b.rx, b.b);
  b.b *= gamma;
  b.zv = (w.array() > 0.0).select(0.0, b.rv);  // the fixed DOFs' part of z_v
  symmetric_product(b.K, b.zv, b.x);           // b.x, b.v: scratch here
  b.b += gamma * gamma * b.x;
  if (b.damping) {
    symmetric_product(b.D, b.zv, b.v);
    b.b += gamma * b.v;
  }
  for (Eigen::Index i = 0; i < w.size(); ++i)
    b.b[i] = w[i] > 0.0 ? b.rv[i] / w[i] + b.b[i] : b.rv[i];
  b.cholesky.solve(b.b, b.zv);
  b.rx += gamma * b.zv;  // z_x = r_x + gamma z_v
  auto z_view = sun::view(z);
  m.join(b.rx, b.zv, z_view);
  return 0;
}

CvodeCounters read_counters(void* memory, bool has_linear_solver) {
  CvodeCounters c;
  // The getters fail only on a null memory; a counter they cannot read stays 0.
  (void)CVodeGetNumSteps(memory, &c.steps);
  (void)CVodeGetNumRhsEvals(memory, &c.rhs_evals);
  (void)CVodeGetNumErrTestFails(memory, &c.error_test_failures);
  (void)CVodeGetNumNonlinSolvIters(memory, &c.newton_iterations);
  (void)CVodeGetNumNonlinSolvConvFails(memory, &c.newton_failures);
  (void)CVodeGetNumLinSolvSetups(memory, &c.linear_setups);
  if (has_linear_solver) {
    (void)CVodeGetNumLinRhsEvals(memory, &c.lin_rhs_evals);
    (void)CVodeGetNumJacEvals(memory, &c.jacobian_evals);
    (void)CVodeGetNumJTSetupEvals(memory, &c.jtimes_setups);
    (void)CVodeGetNumLinIters(memory, &c.linear_iterations);
  }
  return c;
}

CvodeCounters operator+(CvodeCounters a, const CvodeCounters& b) {
  a.steps += b.steps;
  a.rhs_evals += b.rhs_evals;
  a.lin_rhs_evals += b.lin_rhs_evals;
  a.jacobian_evals += b.jacobian_evals;
  a.jtimes_setups += b.jtimes_setups;
  a.error_test_failures += b.error_test_failures;
  a.newton_iterations += b.newton_iterations;
  a.newton_failures += b.newton_failures;
  a.linear_iterations += b.linear_iterations;
  a.linear_setups += b.linear_setups;
  a.restarts += b.restarts;
  return a;
}

std::vector<ParameterSpec> cvode_options(CvodeMethod method) {
  const bool bdf = method == CvodeMethod::bdf;
  std::vector<ParameterSpec> options = {
      ParameterSpec::positive("rtol", 1e-6, "relative tolerance"),
      ParameterSpec::positive("atol", 1e-6,
                              "absolute tolerance; equal to rtol, the error weights "
                              "1/(rtol |y_i| + atol) are those of the mixed-max norm"),
      ParameterSpec::integer("max_steps", 100000, 1, 1000000000000L,
                             "internal steps allowed per step() call (per output interval)"),
      ParameterSpec::non_negative("min_step", 0.0,
                                  "smallest internal step |h| (0: none); an error test that "
                                  "fails at it ends the step with CV_ERR_FAILURE"),
      ParameterSpec::integer("max_order", bdf ? 5 : 12, 1, bdf ? 5 : 12, "maximum order"),
      ParameterSpec::choice("linear_solver", kLinearSolverChoices, 0,
                            "Newton linear solver; auto: dense up to 200 unknowns, beyond "
                            "that klu with the analytic Jacobian, else spgmr"),
      ParameterSpec::choice("preconditioner", {"none", "cholmod"}, 0,
                            "with linear_solver=spgmr on a mechanical system: cholmod "
                            "preconditions by the factorized velocity block M - gamma D - "
                            "gamma^2 K (the notes' definite K)"),
  };
  if (!bdf)
    options.push_back(ParameterSpec::choice(
        "nonlinear_solver", {"newton", "fixed-point"}, 0,
        "newton (with linear_solver) or fixed-point (functional iteration, no Jacobian)"));
  return options;
}

}  // namespace

struct CvodeIntegrator::Impl {
  CvodeMethod method;
  MethodInfo info;
  double rtol;
  double atol;
  long max_steps;
  double min_step;
  int max_order;
  std::optional<CvodeLinearSolver> requested;  // nullopt: auto
  bool fixed_point;
  bool preconditioned;  // preconditioner=cholmod

  CvodeLinearSolver active = CvodeLinearSolver::dense;
  Binding binding;
  sun::ErrorLog log;
  sun::Continuation continuation;
  CvodeCounters base;  // counters of the runs before the last reinitialization
  // Declared in creation order, destroyed in reverse: CVODE memory first, context last.
  sun::Context context;
  sun::Vector y;
  sun::Matrix A;
  sun::LinearSolver linear_solver;
  sun::NonlinearSolver nonlinear_solver;
  sun::SolverMemory<CVodeFree> memory;

  CvodeLinearSolver resolve(const Problem& p) const {
    if (fixed_point) return CvodeLinearSolver::none;
    return requested.value_or(auto_linear_solver(p));
  }
  bool has_linear_solver() const { return active != CvodeLinearSolver::none; }

  void release() {
    memory.reset();
    nonlinear_solver.reset();
    linear_solver.reset();
    A.reset();
    y.reset();
    binding.klu = nullptr;
    binding.pattern_outer.clear();
    binding.pattern_inner.clear();
    binding.A = ImplicitSystemMatrix{};
  }

  CvodeCounters total() const {
    return memory ? base + read_counters(memory.get(), has_linear_solver()) : base;
  }

  void attach_linear_solver(const Problem& p, Eigen::Index n) {
    SUNContext ctx = context.get();
    void* mem = memory.get();
    const auto size = static_cast<sunindextype>(n);
    switch (active) {
      case CvodeLinearSolver::dense:
        A.reset(sun::check_created(SUNDenseMatrix(size, size, ctx), "SUNDenseMatrix"));
        linear_solver.reset(
            sun::check_created(SUNLinSol_Dense(y.get(), A.get(), ctx), "SUNLinSol_Dense"));
        break;
      case CvodeLinearSolver::klu:
        // Starts with room for the diagonal; the first Jacobian sets the real pattern.
        A.reset(
            sun::check_created(SUNSparseMatrix(size, size, size, CSC_MAT, ctx), "SUNSparseMatrix"));
        linear_solver.reset(
            sun::check_created(SUNLinSol_KLU(y.get(), A.get(), ctx), "SUNLinSol_KLU"));
        binding.klu = linear_solver.get();
        // J = [[0, I], [M^-1 K, M^-1 D]] of a mechanical system has a structurally symmetric
        // pattern, for which AMD orders better than KLU's default COLAMD (about 20% faster on
        // the default cloth).
        sun::check_flag(sun::Module::other, "SUNLinSol_KLUSetOrdering",
                        SUNLinSol_KLUSetOrdering(binding.klu, 0));
        break;
      case CvodeLinearSolver::spgmr:
        linear_solver.reset(sun::check_created(
            SUNLinSol_SPGMR(y.get(), preconditioned ? SUN_PREC_RIGHT : SUN_PREC_NONE,
                            kKrylovDimension, ctx),
            "SUNLinSol_SPGMR"));
        break;
      case CvodeLinearSolver::pcg:
        linear_solver.reset(sun::check_created(
            SUNLinSol_PCG(y.get(), SUN_PREC_NONE, kKrylovDimension, ctx), "SUNLinSol_PCG"));
        break;
      case CvodeLinearSolver::none:
        nonlinear_solver.reset(sun::check_created(SUNNonlinSol_FixedPoint(y.get(), 0, ctx),
                                                  "SUNNonlinSol_FixedPoint"));
        sun::check_flag(sun::Module::cvode, "CVodeSetNonlinearSolver",
                        CVodeSetNonlinearSolver(mem, nonlinear_solver.get()));
        return;
    }
    sun::check_flag(sun::Module::cvode_ls, "CVodeSetLinearSolver",
                    CVodeSetLinearSolver(mem, linear_solver.get(), A.get()));
    if (preconditioned) {
      const MechanicalSystem& m = *p.mechanical();
      binding.system = &m;
      binding.damping = m.velocity_dependent();
      for (Vec* v : {&binding.x, &binding.v, &binding.rx, &binding.rv, &binding.b, &binding.zv})
        v->resize(m.dofs());
      sun::check_flag(sun::Module::cvode_ls, "CVodeSetPreconditioner",
                      CVodeSetPreconditioner(mem, schur_setup, schur_solve));
    }
    if (!p.has_jacobian()) return;  // CVODE's difference quotients for J or J v
    if (active == CvodeLinearSolver::dense)
      sun::check_flag(sun::Module::cvode_ls, "CVodeSetJacFn", CVodeSetJacFn(mem, dense_jacobian));
    else if (active == CvodeLinearSolver::klu)
      sun::check_flag(sun::Module::cvode_ls, "CVodeSetJacFn", CVodeSetJacFn(mem, sparse_jacobian));
    else
      sun::check_flag(sun::Module::cvode_ls, "CVodeSetJacTimes",
                      CVodeSetJacTimes(mem, jtimes_setup, jtimes));
  }
};

CvodeIntegrator::CvodeIntegrator(CvodeMethod method, const Parameters& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.method = method;
  m.info = method == CvodeMethod::bdf ? cvode_bdf_entry().info : cvode_adams_entry().info;
  m.rtol = options.real("rtol");
  m.atol = options.real("atol");
  m.max_steps = options.integer("max_steps");
  m.min_step = options.real("min_step");
  m.max_order = static_cast<int>(options.integer("max_order"));
  m.requested = parse_linear_solver(options.choice("linear_solver"));
  m.fixed_point =
      options.has("nonlinear_solver") && options.choice("nonlinear_solver") == "fixed-point";
  m.preconditioned = options.choice("preconditioner") == "cholmod";
  if (m.preconditioned && (m.fixed_point || m.requested != CvodeLinearSolver::spgmr))
    throw InvalidParameter(
        "preconditioner: invalid value 'cholmod' with this linear solver; accepted: cholmod "
        "with linear_solver=spgmr (and the Newton iteration), else none");
}

CvodeIntegrator::~CvodeIntegrator() = default;

const MethodInfo& CvodeIntegrator::info() const {
  return impl_->info;
}

std::optional<std::string> CvodeIntegrator::not_applicable(const Problem& p) const {
  const CvodeLinearSolver s = impl_->resolve(p);
  if (s == CvodeLinearSolver::klu && !p.has_jacobian())
    return fmt::format("{} with linear_solver=klu needs an analytic Jacobian; {} has none",
                       impl_->info.name, p.name());
  if (impl_->preconditioned &&
      (p.mechanical() == nullptr || !p.mechanical()->has_force_jacobians()))
    return fmt::format(
        "{} with preconditioner=cholmod needs a mechanical system with K and D; {} has none",
        impl_->info.name, p.name());
  if (s == CvodeLinearSolver::pcg && p.mechanical() != nullptr)
    return fmt::format(
        "{} with linear_solver=pcg needs a symmetric positive-definite Newton matrix "
        "I - gamma J; the first-order form y = [x; v] of {} is not symmetric",
        impl_->info.name, p.name());
  return std::nullopt;
}

void CvodeIntegrator::init(const Problem& p, double t0, const Vec& y0) {
  if (auto why = not_applicable(p)) throw std::invalid_argument(*why);
  Impl& m = *impl_;
  m.release();
  if (!m.context) m.context = sun::make_context();
  m.active = m.resolve(p);
  m.base = {};
  m.binding.problem = &p;
  m.binding.flag_nonfinite = true;

  const Eigen::Index n = y0.size();
  m.y = sun::make_vector(n, m.context.get());
  sun::view(m.y.get()) = y0;
  m.memory.reset(sun::check_created(
      CVodeCreate(m.method == CvodeMethod::bdf ? CV_BDF : CV_ADAMS, m.context.get()),
      "CVodeCreate"));
  void* mem = m.memory.get();
  using sun::check_flag, sun::Module;
  check_flag(Module::cvode, "CVodeInit", CVodeInit(mem, sun::rhs_callback, t0, m.y.get()));
  check_flag(Module::cvode, "CVodeSetUserData",
             CVodeSetUserData(mem, static_cast<sun::RhsBinding*>(&m.binding)));
  check_flag(Module::cvode, "CVodeSetErrHandlerFn",
             CVodeSetErrHandlerFn(mem, sun::ErrorLog::handler, &m.log));
  check_flag(Module::cvode, "CVodeSStolerances", CVodeSStolerances(mem, m.rtol, m.atol));
  check_flag(Module::cvode, "CVodeSetMaxNumSteps", CVodeSetMaxNumSteps(mem, m.max_steps));
  check_flag(Module::cvode, "CVodeSetMaxOrd", CVodeSetMaxOrd(mem, m.max_order));
  if (m.min_step > 0.0)
    check_flag(Module::cvode, "CVodeSetMinStep", CVodeSetMinStep(mem, m.min_step));
  if (m.method == CvodeMethod::bdf)
    check_flag(Module::cvode, "CVodeSetStabLimDet", CVodeSetStabLimDet(mem, SUNTRUE));
  m.attach_linear_solver(p, n);

  m.continuation.resize(n);
  m.continuation.record(t0, 0.0, y0);  // direction 0: the first step may go either way
}

StepStatus CvodeIntegrator::step(const Problem& p, double t, double h, Vec& y, StepStats& stats) {
  Impl& m = *impl_;
  if (!m.memory) {
    stats.message = "cvode: step() before init()";
    return StepStatus::solver_error;
  }
  if (h == 0.0) return StepStatus::ok;
  m.binding.problem = &p;
  const CvodeCounters before = m.total();
  const long factorizations_before = m.binding.factorizations;
  N_Vector yv = m.y.get();
  if (!m.continuation.continues(t, h, y)) {
    // A new initial value problem at (t, y). CVODE zeroes its counters on reinit; keep them.
    m.base = before;
    ++m.base.restarts;
    sun::view(yv) = y;
    const int flag = CVodeReInit(m.memory.get(), t, yv);
    if (flag < 0) {
      stats.message = sun::flag_message(sun::Module::cvode, "CVodeReInit", flag);
      m.continuation.invalidate();
      return StepStatus::solver_error;
    }
  }
  m.log.last_error.clear();
  double t_reached = t;
  const int flag = CVode(m.memory.get(), t + h, yv, &t_reached, CV_NORMAL);
  const CvodeCounters after = m.total();
  stats.newton_iterations += after.newton_iterations - before.newton_iterations;
  stats.linear_iterations += after.linear_iterations - before.linear_iterations;
  stats.factorizations += m.binding.factorizations - factorizations_before;
  // One linear solve per Newton iteration.
  if (m.has_linear_solver())
    stats.linear_solves += after.newton_iterations - before.newton_iterations;
  if (flag < 0) {
    stats.message = sun::flag_message(sun::Module::cvode, "CVode", flag);
    if (!m.log.last_error.empty()) stats.message += ": " + m.log.last_error;
    m.continuation.invalidate();
    return StepStatus::solver_error;
  }
  y = sun::view(yv);
  if (!y.allFinite()) {
    stats.message = fmt::format("cvode: non-finite state at t = {}", t + h);
    m.continuation.invalidate();
    return StepStatus::diverged;
  }
  m.continuation.record(t + h, h, y);
  return StepStatus::ok;
}

CvodeCounters CvodeIntegrator::solver_counters() const {
  return impl_->total();
}

CvodeLinearSolver CvodeIntegrator::linear_solver() const {
  return impl_->active;
}

const IntegratorEntry& cvode_bdf_entry() {
  static const IntegratorEntry entry{
      MethodInfo{"cvode-bdf", 5, Family::reference, true,
                 "SUNDIALS CVODE, variable-order BDF (1-5) with Newton; dense, KLU, GMRES or "
                 "CG linear solves"},
      cvode_options(CvodeMethod::bdf),
      [](const Parameters& options) -> std::unique_ptr<Integrator> {
        return std::make_unique<CvodeIntegrator>(CvodeMethod::bdf, options);
      }};
  return entry;
}

const IntegratorEntry& cvode_adams_entry() {
  static const IntegratorEntry entry{
      MethodInfo{"cvode-adams", 12, Family::reference, true,
                 "SUNDIALS CVODE, variable-order Adams-Moulton (1-12) with Newton or "
                 "fixed-point iteration"},
      cvode_options(CvodeMethod::adams),
      [](const Parameters& options) -> std::unique_ptr<Integrator> {
        return std::make_unique<CvodeIntegrator>(CvodeMethod::adams, options);
      }};
  return entry;
}

}  // namespace odestudy
