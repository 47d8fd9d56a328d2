// Runs of the linearized implicit methods (baraff-witkin, implicit-euler-cg) with options given
// as `key=value`, for the linear solvers' tests (test_linear_solvers.cpp, test_multigrid.cpp).
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "odestudy/integrators/registry.hpp"

namespace odestudy {

inline constexpr double kFrame = 1.0 / 60.0;

// The method `name` with its default options, then the assignments.
inline std::unique_ptr<Integrator> method(const std::string& name,
                                          const std::vector<std::string>& assignments) {
  const IntegratorEntry* e = find_integrator(name);
  Parameters o(e->options);
  for (const auto& a : assignments) {
    auto [key, value] = split_assignment(a);
    o.set(key, value);
  }
  return e->make(o);
}

// `steps` frames of baraff-witkin with the given options from y (advanced in place); the summed
// counters. Every step must succeed.
inline StepStats fall(const Problem& p, const std::vector<std::string>& options, long steps,
                      Vec& y) {
  auto m = method("baraff-witkin", options);
  m->init(p, 0.0, y);
  StepStats stats;
  for (long k = 0; k < steps; ++k) {
    const StepStatus status = m->step(p, static_cast<double>(k) * kFrame, kFrame, y, stats);
    EXPECT_EQ(status, StepStatus::ok) << stats.message;
    if (status != StepStatus::ok) break;
  }
  return stats;
}

}  // namespace odestudy
