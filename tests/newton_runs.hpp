// Fixed steps of a Newton method (implicit-euler, implicit-midpoint) with the options given:
// the state and the Newton iterations after each step, the linear solves in all; a failed
// step is a test failure and ends the run.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/stage_newton.hpp"

namespace odestudy {

// StageNewton's options with the line search, tolerance and iteration cap given.
inline Parameters stage_newton_options(const std::string& line_search, double tol,
                                       long max_iterations) {
  Parameters o(StageNewton::options());
  o.set("newton_line_search", line_search);
  o.set_value("newton_tol", tol);
  o.set("newton_max", std::to_string(max_iterations));
  return o;
}

struct NewtonRun {
  std::vector<Vec> states;  // after each step
  std::vector<long> iterations;
  long linear_solves = 0;
  long backtracks = 0;
};

inline NewtonRun run_newton_steps(const Problem& p, const std::string& method,
                                  const Parameters& options, double h, long steps) {
  auto m = make_integrator(method, options);
  Vec y = p.initial_state();
  m->init(p, 0.0, y);
  NewtonRun r;
  for (long k = 0; k < steps; ++k) {
    StepStats stats;
    const StepStatus s = m->step(p, h * static_cast<double>(k), h, y, stats);
    EXPECT_EQ(s, StepStatus::ok) << method << ": " << stats.message;
    if (s != StepStatus::ok) break;
    r.states.push_back(y);
    r.iterations.push_back(stats.newton_iterations);
    r.linear_solves += stats.linear_solves;
    r.backtracks += stats.line_search_backtracks;
  }
  return r;
}

}  // namespace odestudy
