// The list of problems. Adding one: write its file pair with an entry function, and add one
// line to the table in registry.cpp.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "odestudy/problems/problem.hpp"

namespace odestudy {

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
};

const std::vector<ProblemEntry>& problem_registry();
const ProblemEntry* find_problem(std::string_view name);
std::vector<std::string> problem_names();

// Builds the named problem with its defaults overridden by "name=value" assignments.
std::unique_ptr<Problem> make_problem(std::string_view name,
                                      const std::vector<std::string>& assignments = {});

}  // namespace odestudy
