// Exponential decay, the notes' first stability example ("Beispiel für die Instabilität des
// Euler-Integrationsverfahrens"):
//
//   y' = -k y,   y(0) = y0,   exact: y(t) = y0 exp(-k t).
//
// Parameters: k > 0 (default 1), y0 finite (default 1). Stiffness: the eigenvalue is -k, so
// explicit Euler oscillates for h > 1/k and diverges for h > 2/k. No mechanical view, no
// energy; the Jacobian is the 1x1 matrix [-k].
#pragma once

#include "odestudy/problems/problem.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {

class ExponentialDecay final : public Problem {
 public:
  explicit ExponentialDecay(const Parameters& p);
  std::string_view name() const override { return "exponential-decay"; }
  Vec initial_state() const override;
  double default_t_end() const override { return 4.0; }
  bool has_jacobian() const override { return true; }
  std::optional<Vec> exact(double t) const override;

 protected:
  void eval_rhs(double t, CRef y, VRef dydt) const override;
  void eval_jacobian(double t, CRef y, SpMat& J) const override;

 private:
  double k_, y0_;
};

}  // namespace odestudy
