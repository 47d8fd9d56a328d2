// Reference solutions at given times, and how far each can be trusted.
//
// A reference is the exact solution where the problem has one, else CVODE BDF at a tight
// tolerance. A CVODE reference is checked, not assumed: it is recomputed at rtol/10 and its
// floor - the estimated maximum error of its states in the mixed-max norm of
// analysis/norms.hpp - is the largest difference between the two runs. That estimate rests on
// CVODE's error shrinking with the tolerance (the rtol/10 run being several times more
// accurate), so where an exact solution exists the measured error is reported beside it.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "odestudy/problems/problem.hpp"

namespace odestudy {

struct Reference {
  std::vector<double> times;
  std::vector<Vec> states;   // states[i] = y(times[i])
  std::string source;        // "exact" or "cvode-bdf"
  double rtol = 0.0;         // CVODE's tolerances (atol = rtol); 0 for "exact"
  double floor = 0.0;        // estimated max error of `states`, mixed-max norm
  std::string floor_method;  // "exact" or "vs rtol/10 run"
  // For a CVODE reference of a problem that has an exact solution: the measured max error.
  std::optional<double> exact_error;
  EvalCounters cost;  // evaluations of the problem spent on this reference (all runs)
};

// CVODE BDF (cvode-bdf with linear_solver=auto: dense up to 200 unknowns, else KLU on the
// analytic Jacobian when the problem has one, else GMRES) from (t0, initial_state()) to each
// of `times` (non-decreasing, >= t0), at rtol and atol = rtol: CVODE's error weights
// 1/(rtol (|y_i| + 1)) are then exactly those of the mixed-max norm. The floor comes from a
// second run at rtol/10. The problem's counters keep running (cost is their difference).
// Throws std::invalid_argument for bad times and std::runtime_error when CVODE fails.
Reference cvode_reference(const Problem& p, double t0, const std::vector<double>& times,
                          double rtol = 1e-12);

// The exact solution when p.exact(t) has a value (floor: evaluation round-off, a few eps),
// else cvode_reference.
Reference make_reference(const Problem& p, double t0, const std::vector<double>& times,
                         double rtol = 1e-12);

}  // namespace odestudy
