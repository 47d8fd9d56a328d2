// The classical Runge-Kutta method (rk4) on the damped spring, 500 steps of h = 0.01: the run
//   odestudy run --problem damped-spring --set kd=0.2 --integrator rk4 --steps 500
// Prints its status, counters and final state under the names of `odestudy run --json`.
#include <cstdio>
#include <string>

#include <odestudy/analysis/driver.hpp>
#include <odestudy/integrators/registry.hpp>
#include <odestudy/problems/registry.hpp>

int main() {
  auto problem = odestudy::make_problem("damped-spring", {"kd=0.2"});  // the other defaults
  auto integrator = odestudy::make_integrator("rk4");
  odestudy::RunSpec spec;  // t0 = 0
  spec.t_end = problem->default_t_end();
  spec.steps = 500;
  const odestudy::RunResult r = odestudy::integrate(*problem, *integrator, spec);

  std::printf("status %s\n", std::string(odestudy::run_status_name(r.status)).c_str());
  std::printf("steps_done %ld\nrhs_evals %ld\nfinal_state", r.steps_done, r.evals.rhs);
  for (double y : r.y_final) std::printf(" %.16e", y);  // 17 significant digits: exact
  std::printf("\n");
  return r.status == odestudy::RunStatus::ok ? 0 : 1;
}
