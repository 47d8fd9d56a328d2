// Boost.Odeint runge_kutta4 (Boost 1.74, boost/numeric/odeint/stepper/runge_kutta4.hpp) on
// Eigen vectors through odeint's vector_space_algebra (external/eigen/eigen.hpp). References:
// Ahnert and Mulansky, "Odeint - solving ordinary differential equations in C++", AIP Conf.
// Proc. 1389, 2011; Hairer, Norsett and Wanner, Solving ODEs I, Sec. II.1.
//
// The classical Runge-Kutta method (Kutta 1901), order 4, four f evaluations a step:
//   k1 = f(t, y),  k2 = f(t + h/2, y + h/2 k1),  k3 = f(t + h/2, y + h/2 k2),
//   k4 = f(t + h, y + h k3),  y+ = y + h/6 (k1 + 2 k2 + 2 k3 + k4).
// Stability: R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24; real interval [-2.785, 0], imaginary
// interval |h omega| <= 2 sqrt(2). Odeint writes it as a generic explicit RK with these
// coefficients; with vector_space_algebra each stage update is one Eigen expression
// (no temporaries), and the stepper's stage vectors are sized in init().
#include "odestudy/integrators/odeint/odeint_rk4.hpp"

#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>

// After the stepper: the Eigen adaptors specialize templates the odeint headers declare.
#include <boost/numeric/odeint/external/eigen/eigen.hpp>

namespace odestudy {

namespace {

namespace odeint = boost::numeric::odeint;

class OdeintRk4 final : public Integrator {
 public:
  static const MethodInfo& method() {
    static const MethodInfo info{"odeint-rk4", 4, Family::peer, false,
                                 "Boost.Odeint runge_kutta4 on Eigen vectors"};
    return info;
  }
  const MethodInfo& info() const override { return method(); }
  void init(const Problem& /*p*/, double /*t0*/, const Vec& y0) override {
    stepper_.adjust_size(y0);
  }
  StepStatus step(const Problem& p, double t, double h, Vec& y, StepStats& /*stats*/) override {
    // Odeint's system signature is (x, dxdt, t).
    const auto f = [&p](const Vec& x, Vec& dxdt, double s) { p.rhs(s, x, dxdt); };
    stepper_.do_step(f, y, t, h);
    return y.allFinite() ? StepStatus::ok : StepStatus::diverged;
  }

 private:
  odeint::runge_kutta4<Vec, double, Vec, double, odeint::vector_space_algebra> stepper_;
};

}  // namespace

const IntegratorEntry& odeint_rk4_entry() {
  return entry_for<OdeintRk4>();
}

}  // namespace odestudy
