// The integrator interface: one step of size h from (t, y), with a status instead of an
// exception, and the counters of what the step did.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "odestudy/problems/parameters.hpp"
#include "odestudy/problems/problem.hpp"

namespace odestudy {

enum class Family { explicit_rk, symplectic, implicit, reference, peer };
std::string_view family_name(Family f);

struct MethodInfo {
  std::string name;
  int order = 0;  // declared classical order (on smooth problems)
  Family family = Family::explicit_rk;
  bool adaptive = false;  // error controlled by a tolerance, not by h (CVODE, adaptive ARKODE)
  std::string summary;
};

enum class StepStatus {
  ok,
  diverged,                // non-finite or blown-up state
  linear_solve_failed,     // a linear solve did not converge or the matrix was singular
  nonlinear_solve_failed,  // Newton did not converge within its cap
  solver_error,            // an external solver returned an error flag
};
std::string_view status_name(StepStatus s);

// What the step did beyond right-hand-side evaluations (those are counted by the problem).
struct StepStats {
  long newton_iterations = 0;
  // Newton trial steps the line search rejected (integrators/stage_newton.hpp)
  long line_search_backtracks = 0;
  long linear_iterations = 0;  // iterative linear-solver iterations (CG, GMRES)
  long linear_solves = 0;      // direct or iterative solves
  long factorizations = 0;     // numeric sparse (incomplete) Cholesky factorizations
  long solver_fallbacks = 0;   // iterative solves that hit their cap and were redone directly
  long constraint_iterations = 0;
  double constraint_violation = 0.0;  // max relative violation after the last projection
  double last_residual = 0.0;         // the last linear / Newton residual
  std::string message;                // why a step failed
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  virtual const MethodInfo& info() const = 0;

  // Why this method cannot run on p, or nullopt when it can.
  virtual std::optional<std::string> not_applicable(const Problem& /*p*/) const {
    return std::nullopt;
  }
  // The order this implementation attains on p (may differ from info().order, e.g. a
  // method whose handling of velocity-dependent forces lowers its order). Stated in the
  // method's header comment and audited by the convergence analysis.
  virtual int expected_order(const Problem& /*p*/) const { return info().order; }

  // Sizes caches for p; no allocation happens in step() afterwards.
  virtual void init(const Problem& p, double t0, const Vec& y0) = 0;
  // Advances y from t to t + h in place.
  [[nodiscard]] virtual StepStatus step(const Problem& p, double t, double h, Vec& y,
                                        StepStats& stats) = 0;
  // The options whose value the method chose itself in the last init(), as name and value
  // (e.g. solver=auto resolved by the system's size and dimension); empty for most methods.
  virtual std::vector<std::pair<std::string, std::string>> resolved_options() const { return {}; }
};

// The reason a method needing the x'' view refuses a problem without one.
std::optional<std::string> requires_mechanical(const Problem& p, std::string_view method);

}  // namespace odestudy
