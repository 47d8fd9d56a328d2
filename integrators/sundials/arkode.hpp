// SUNDIALS ARKODE (ERKStep) as Integrators: the classical RK4 in fixed-step mode (arkode-rk4,
// the peer of the hand-written rk4 on the same right-hand side) and adaptive Dormand-Prince
// 5(4) (arkode-erk, for work-precision studies). See arkode.cpp for the methods.
#pragma once

#include <memory>

#include "odestudy/integrators/registry.hpp"

namespace odestudy {

enum class ArkodeMethod {
  rk4,             // one classical RK4 step of exactly h per step() call
  dormand_prince,  // adaptive DP5(4) to t + h, interpolated there
};

// ARKODE's own counters since init().
struct ArkodeCounters {
  long steps = 0;                // accepted internal steps
  long step_attempts = 0;        // accepted and rejected
  long rhs_evals = 0;            // nfe as ARKODE counts it
  long error_test_failures = 0;  // rejected steps (adaptive only)
};

class ArkodeIntegrator final : public Integrator {
 public:
  // options: those of arkode_rk4_entry() or arkode_erk_entry() (with their defaults).
  ArkodeIntegrator(ArkodeMethod method, const Parameters& options);
  ~ArkodeIntegrator() override;
  ArkodeIntegrator(const ArkodeIntegrator&) = delete;
  ArkodeIntegrator& operator=(const ArkodeIntegrator&) = delete;

  const MethodInfo& info() const override;
  void init(const Problem& p, double t0, const Vec& y0) override;
  [[nodiscard]] StepStatus step(const Problem& p, double t, double h, Vec& y,
                                StepStats& stats) override;

  [[nodiscard]] ArkodeCounters solver_counters() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

const IntegratorEntry& arkode_rk4_entry();
const IntegratorEntry& arkode_erk_entry();

}  // namespace odestudy
