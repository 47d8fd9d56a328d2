// Position (Störmer-)Verlet, as derived in the notes from the Taylor series in both time
// directions:
//
//   x_{k+1} = 2 x_k - x_{k-1} + h^2 a_k,       a_k = M^{-1} f(t_k, x_k, v_k)
//
// started as the notes say: x_1 = x_0 + h v_0 + h^2/2 a_0 (option start=taylor; start=euler
// is the naive x_1 = x_0 + h v_0, whose O(h^2) error in x_1 is an O(h) error in the initial
// velocity and makes the whole run first order: the start-up study). The velocity does not appear
// in the recurrence; the state reports
//
//   v_{k+1} = (x_{k+1} - x_k) / h + h/2 a_k
//
// which is O(h^2) accurate (the difference quotient is v at the half step; the correction
// moves it to t_{k+1}) and costs no extra evaluation. Velocity-dependent forces use this v_k,
// so damping keeps the method second order (its O(h^2) error perturbs a_k by O(h^2)).
// Order 2, one force evaluation a step; symplectic in (x_k, x_{k-1}) for conservative forces,
// stable on x'' = -omega^2 x for omega h <= 2. Not self-starting: a step that does not continue
// the previous one (different y or h) restarts with the Taylor start.
#include "odestudy/integrators/mechanical_method.hpp"
#include "odestudy/integrators/registry.hpp"

namespace odestudy {

namespace {

class Verlet final : public MechanicalMethod {
 public:
  static const MethodInfo& method() {
    static const MethodInfo info{"verlet", 2, Family::symplectic, false,
                                 "x+ = 2x - x- + h^2 a (Stoermer); Taylor start"};
    return info;
  }
  static std::vector<ParameterSpec> options() {
    return {ParameterSpec::choice("start", {"taylor", "euler"}, 0,
                                  "first step: x1 = x0 + h v0 + h^2/2 a0 (the notes'), or the "
                                  "naive x1 = x0 + h v0 (order 1)")};
  }
  explicit Verlet(const Parameters& o)
      : start_(o.choice("start") == "euler" ? VerletStart::euler : VerletStart::taylor) {}

  const MethodInfo& info() const override { return method(); }
  int expected_order(const Problem& /*p*/) const override {
    return start_ == VerletStart::euler ? 1 : 2;
  }
  StepStatus step(const Problem& p, double t, double h, Vec& y, StepStats& /*stats*/) override {
    verlet_positions(system(p), t, h, y, start_);  // a_k, x_{k+1}
    verlet_finish(system(p), h, y);                // v_{k+1}
    return StepStatus::ok;
  }

 private:
  VerletStart start_;
};

}  // namespace

const IntegratorEntry& verlet_entry() {
  return entry_for<Verlet>(Verlet::options());
}

}  // namespace odestudy
