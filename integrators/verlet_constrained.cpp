// verlet-constrained: position Verlet with a constraint projection (lecture "Feder-Masse-
// Systeme", "Verlet-Integration" and "Constraints"; T. Jakobsen, "Advanced Character
// Physics", GDC 2001):
//
//   a_k     = M^-1 f(x_k, v_k)
//   x_{k+1} = 2 x_k - x_{k-1} + h^2 a_k            (first step: x_1 = x_0 + h v_0 + h^2/2 a_0)
//   x_{k+1} <- project(x_{k+1})                     (Constraints: links, pins, obstacle)
//   v_{k+1} = (x_{k+1} - x_k) / h + h/2 a_k         (velocity readout, O(h^2))
//
// One force evaluation per step. The previous position x_{k-1} is kept between steps; when the
// y passed in is not the one the last step returned, or h changed, the method restarts with
// the Taylor start (a driver that resets the state, or changes h, gets a consistent method).
//
// Order and stability: without active constraints (nothing stretched beyond max_stretch, no
// particle in the obstacle; pins never move) this is Störmer-Verlet: order 2, symplectic and
// time-reversible for conservative forces, stable for h omega_max < 2; the readout velocity is
// second-order accurate, so velocity-dependent forces keep order 2. With active constraints
// the projection is a fixed number of Gauss-Seidel sweeps, not an exact projection onto the
// constraint manifold: the method is then at most first order and, with `links=rigid`, its
// link violation levels off at what the sweeps leave (reported as constraint_violation), so
// expected_order() is 2 for links=max-stretch and 1 for links=rigid.
#include <fmt/format.h>

#include "odestudy/integrators/mechanical_method.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/constraints.hpp"

namespace odestudy {

namespace {

class VerletConstrained final : public MechanicalMethod {
 public:
  static const MethodInfo& method() {
    static const MethodInfo info{"verlet-constrained", 2, Family::symplectic, false,
                                 "position Verlet + Jakobsen constraint projection"};
    return info;
  }
  static std::vector<ParameterSpec> options() {
    return {
        ParameterSpec::integer("iterations", 4, 0, 1000000,
                               "Gauss-Seidel sweeps over the constraints per step"),
        ParameterSpec::choice("links", {"rigid", "max-stretch"}, 1,
                              "structural links: rigid, or at most (1 + max_stretch) l0"),
        ParameterSpec::non_negative("max_stretch", 0.1,
                                    "allowed relative elongation for links=max-stretch"),
    };
  }
  explicit VerletConstrained(const Parameters& o) {
    settings_.iterations = static_cast<int>(o.integer("iterations"));
    settings_.links = o.choice("links") == "rigid" ? LinkMode::rigid : LinkMode::max_stretch;
    settings_.max_stretch = o.real("max_stretch");
  }

  const MethodInfo& info() const override { return method(); }
  std::optional<std::string> not_applicable(const Problem& p) const override {
    if (auto reason = MechanicalMethod::not_applicable(p)) return reason;
    if (p.mechanical()->constraints() == nullptr)
      return fmt::format("{} projects positions onto constraints; {} declares none", info().name,
                         p.name());
    return std::nullopt;
  }
  int expected_order(const Problem& /*p*/) const override {
    return settings_.links == LinkMode::rigid ? 1 : 2;
  }

  StepStatus step(const Problem& p, double t, double h, Vec& y, StepStats& stats) override {
    const MechanicalSystem& m = system(p);
    verlet_positions(m, t, h, y);  // a_k, x_{k+1} in w1_ (integrators/mechanical_method.hpp)
    stats.constraint_violation = m.constraints()->project(w1_, settings_);
    stats.constraint_iterations += settings_.iterations;
    if (!w1_.allFinite()) {
      stats.message = fmt::format("{}: non-finite state at t = {:g}", info().name, t + h);
      return StepStatus::diverged;
    }
    verlet_finish(m, h, y);  // v_{k+1} from the projected position
    return StepStatus::ok;
  }

 private:
  ProjectionSettings settings_;
};

}  // namespace

const IntegratorEntry& verlet_constrained_entry() {
  return entry_for<VerletConstrained>(VerletConstrained::options());
}

}  // namespace odestudy
