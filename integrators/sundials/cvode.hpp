// SUNDIALS CVODE as an Integrator: the reference solver of the study (cvode-bdf) and its
// non-stiff sibling (cvode-adams). See cvode.cpp for the methods, their orders and stability.
//
// step(t, h) integrates from t to t + h in CVODE's normal mode: CVODE chooses its own internal
// steps and orders and interpolates the solution at t + h, so its internal state may run ahead
// of the requested time. A call whose (t, y) does not continue the previous step is a new
// initial value problem and reinitializes CVODE there.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "odestudy/integrators/registry.hpp"

namespace odestudy {

enum class CvodeMethod { bdf, adams };

// How CVODE solves the linear systems (I - gamma J) x = b of its Newton iteration.
enum class CvodeLinearSolver {
  dense,  // dense LU; analytic J (densified) when the problem has one, else difference quotients
  klu,    // sparse LU (KLU) on the problem's analytic sparse Jacobian
  spgmr,  // unpreconditioned GMRES; J v from the analytic J, else difference quotients
  pcg,    // unpreconditioned CG; needs I - gamma J symmetric positive definite
  none,   // fixed-point (functional) iteration, no linear solves (cvode-adams only)
};
std::string_view linear_solver_name(CvodeLinearSolver s);

// The linear solver `auto` picks for p: dense up to 200 unknowns; beyond, KLU when p has an
// analytic Jacobian, else GMRES (a dense difference-quotient Jacobian would cost n rhs calls).
CvodeLinearSolver auto_linear_solver(const Problem& p);

// CVODE's own counters since init(), summed over the reinitializations that step() performs.
struct CvodeCounters {
  long steps = 0;                // nst: internal steps
  long rhs_evals = 0;            // nfe: f evaluations of the integrator proper
  long lin_rhs_evals = 0;        // nfeLS: f evaluations for difference-quotient J or J v
  long jacobian_evals = 0;       // nje: Jacobian matrices (analytic or difference quotients)
  long jtimes_setups = 0;        // Jacobian evaluations behind the analytic J v (GMRES, CG)
  long error_test_failures = 0;  // netf
  long newton_iterations = 0;    // nni (fixed-point iterations with that solver)
  long newton_failures = 0;      // ncfn: nonlinear convergence failures
  long linear_iterations = 0;    // nli: Krylov iterations
  long linear_setups = 0;        // nsetups: Newton-matrix setups (factorizations)
  long restarts = 0;             // reinitializations by step() (discontinuous calls)
};

class CvodeIntegrator final : public Integrator {
 public:
  // options: those of cvode_bdf_entry() or cvode_adams_entry() (with their defaults).
  CvodeIntegrator(CvodeMethod method, const Parameters& options);
  ~CvodeIntegrator() override;
  CvodeIntegrator(const CvodeIntegrator&) = delete;
  CvodeIntegrator& operator=(const CvodeIntegrator&) = delete;

  const MethodInfo& info() const override;
  // Refuses klu on a problem without an analytic Jacobian, and pcg on a mechanical system
  // (the Newton matrix of y = [x; v] is not symmetric).
  std::optional<std::string> not_applicable(const Problem& p) const override;
  void init(const Problem& p, double t0, const Vec& y0) override;
  [[nodiscard]] StepStatus step(const Problem& p, double t, double h, Vec& y,
                                StepStats& stats) override;

  [[nodiscard]] CvodeCounters solver_counters() const;
  // The linear solver in use since init() (auto resolved).
  [[nodiscard]] CvodeLinearSolver linear_solver() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

const IntegratorEntry& cvode_bdf_entry();
const IntegratorEntry& cvode_adams_entry();

}  // namespace odestudy
