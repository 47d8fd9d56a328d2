// The list of problems. Adding one: write its file pair with an entry function, and add one
// line to the table in registry.cpp.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "odestudy/problems/problem.hpp"

namespace odestudy {

// A spring network's size from its parameters alone: what a memory estimate needs before the
// problem is built (app/cmd_run.cpp refuses a run that would not fit).
struct NetworkSize {
  double particles = 0.0;
  double springs = 0.0;
  // The directions the particles' initial positions span (2: a flat cloth; 3: a body), which
  // solver=auto's choice depends on (integrators/linearized_implicit.hpp).
  int dimensions = 3;
  double dofs() const { return 3.0 * particles; }
  // Stored entries of K (and of D): a 3x3 block per particle and two per spring.
  double jacobian_entries() const { return 9.0 * (particles + 2.0 * springs); }
  // The problem's own storage: the peak resident memory of `odestudy run` on the default
  // cloth at n = 128 and 256 less that at n = 2, over the particles, is 5.3 kB (springs, their
  // packed and coloured copies, the block pattern, K and D), rounded up to 6 kB.
  double problem_bytes() const { return 6144.0 * particles; }
};

struct ProblemEntry {
  std::string name;
  std::string summary;
  std::vector<ParameterSpec> parameters;
  bool mechanical = false;  // offers the x'' view
  bool has_exact = false;   // exact solution for the default parameters
  bool has_energy = false;
  // Builds the problem from validated parameters; throws InvalidParameter for a combination
  // of values that is rejected as a whole (e.g. an obstacle that starts inside the cloth).
  std::function<std::unique_ptr<Problem>(const Parameters&)> make;
  // What the convergence audit uses unless the user sets otherwise: parameter overrides
  // (a small cloth) and the end time (0: the problem's default).
  std::vector<std::string> audit_parameters = {};
  double audit_t_end = 0.0;
  // The size of the problem the parameters describe, without building it; empty when unknown.
  std::function<NetworkSize(const Parameters&)> size = {};
};

const std::vector<ProblemEntry>& problem_registry();
const ProblemEntry* find_problem(std::string_view name);
std::vector<std::string> problem_names();

// Builds the named problem with its defaults overridden by "name=value" assignments.
std::unique_ptr<Problem> make_problem(std::string_view name,
                                      const std::vector<std::string>& assignments = {});

}  // namespace odestudy
