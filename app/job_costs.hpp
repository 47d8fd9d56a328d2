// Static cost estimates of the sweeps' jobs, for a first run that has no timing file (the job
// layer, app/jobs.hpp, schedules the most costly first): the scale of the job's problem in its
// command times the relative cost of its method. Both are read off one timed full report
// (processor seconds per job on this 2-core machine, reports/data/timings.json): the pairs on
// the cloth cost 0.5 to 11 s, those on the small problems 0.001 to 2.5 s. The estimates only
// order the jobs, and are meant to be right within a factor of about three on the costly
// ones; an overestimate only starts a job early, an underestimate of a long one can make it
// the last to run.
#pragma once

#include <string_view>

#include "odestudy/integrators/registry.hpp"

namespace odestudy::app {

// The seconds of an explicit Euler job of this command on this problem (or stability test),
// over its relative cost 0.5.
inline double problem_scale(std::string_view command, std::string_view problem) {
  if (problem == "cloth") return command == "convergence" ? 1.0 : 2.0;
  if (command == "energy" && problem == "damped-spring") return 0.25;  // 1e4 periods
  if (command == "energy" || problem == "spring") return 0.05;
  return 0.01;
}

// A method's cost relative to a fixed-step RK4 job (2): explicit methods by their stages
// (one per order), symplectic ones one force a step, Newton with a direct solve every step
// (the options say which implicit methods do) ten times RK4's, CG about RK4's, the adaptive
// methods a few steps per tolerance.
inline double method_factor(const IntegratorEntry& m) {
  if (m.info.adaptive) return 0.1;
  switch (m.info.family) {
    case Family::explicit_rk:
      return 0.5 * m.info.order;
    case Family::symplectic:
      return 0.5;
    case Family::implicit:
      return Parameters(m.options).has("newton_tol") ? 10.0 : 2.0;
    case Family::peer:
    case Family::reference:
      return 2.5;
  }
  return 1.0;
}

}  // namespace odestudy::app
