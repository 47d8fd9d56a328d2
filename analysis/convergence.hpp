// The convergence-order audit of one (problem, integrator) pair.
//
// The pair runs at N = n0 2^j steps over [0, T]; each run's error against the reference (the
// exact solution, or CVODE BDF at rtol 1e-12) is measured at the final time and as the
// maximum over sample times common to all runs, in the mixed-max norm (analysis/norms.hpp).
// The observed order is the least-squares slope of log(error) against log(h), fitted over the
// asymptotic range only: points with error above `max_error` (pre-asymptotic) and points
// within `floor_factor` of the accuracy floor (the reference's estimated floor, or round-off
// ~ N eps) are left out, and each point says why. The verdict compares the slope with the
// order this implementation should attain on the problem (Integrator::expected_order), within
// `tolerance` (0.15). The verdict uses the max-over-samples error, the order of the global
// error on the whole interval; the final-time order is reported beside it.
//
// Adaptive methods (CVODE, adaptive ARKODE) have no step to refine; they are audited over a
// sweep of rtol instead, and the slope of error against rtol (tolerance proportionality,
// ideally 1) is reported for information, without a verdict.
//
// The local error (option `local`): for the same step sizes h = T/N, one step from the initial
// state, against the reference at t = h. A method of order p makes a local error of order
// p + 1, which is the expected order then; the global error is of order p because the N = T/h
// local errors accumulate (the notes' "Fehler akkumulieren sich"). For position Verlet the one
// step is its start-up step.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "odestudy/analysis/driver.hpp"
#include "odestudy/analysis/reference.hpp"
#include "odestudy/integrators/registry.hpp"

namespace odestudy {

struct ConvergenceOptions {
  long n0 = 16;              // coarsest step count (a multiple of samples)
  int refinements = 11;      // runs at n0, 2 n0, ..., n0 2^(refinements-1)
  int max_refinements = 15;  // more while fewer than 3 points are in the asymptotic range
  int samples = 8;           // sample times t_j = T j / samples for the max error
  double t_end = 0.0;        // 0: the problem's default
  double max_error = 1e-2;
  double floor_factor = 100.0;
  double tolerance = 0.15;
  std::vector<double> rtols = {1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10};
  bool local = false;  // the error of one step instead of the global error (header comment)
};

struct ConvergencePoint {
  long steps = 0;  // 0 for a tolerance-sweep point
  double dt = 0.0;
  double rtol = 0.0;  // tolerance-sweep points only
  RunStatus status = RunStatus::ok;
  double error_final = 0.0;
  double error_max = 0.0;
  long rhs_evals = 0;
  bool used = false;        // inside the fitted range of the max error (the verdict's)
  bool used_final = false;  // inside the fitted range of the final error
  std::string note;         // why a point was left out
};

struct ConvergenceRow {
  std::string problem;
  std::string integrator;
  std::string status;                        // "ok", "n/a", "failed"
  std::string reason;                        // for n/a and failed
  std::string axis;                          // "dt" or "rtol"
  std::optional<int> expected_order;         // none for adaptive methods
  std::optional<double> observed_order;      // slope of the final error
  std::optional<double> observed_order_max;  // slope of the max-over-samples error
  std::string verdict;                       // "agrees", "disagrees", "inconclusive", "info"
  std::string reference;
  double reference_floor = 0.0;
  std::vector<ConvergencePoint> points;
};

// The reference at the sample times of the audit (shared by all integrators on a problem).
struct AuditReference {
  double t_end = 0.0;
  std::vector<double> times;
  Reference ref;
};
AuditReference audit_reference(const Problem& p, const ConvergenceOptions& o);

// The audit of the method with its default options, or with the given ones.
ConvergenceRow audit_convergence(const Problem& p, const IntegratorEntry& method,
                                 const AuditReference& ref, const ConvergenceOptions& o);
ConvergenceRow audit_convergence(const Problem& p, const IntegratorEntry& method,
                                 const Parameters& options, const AuditReference& ref,
                                 const ConvergenceOptions& o);

}  // namespace odestudy
