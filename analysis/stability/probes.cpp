// The probes that measure a method through its own step() (analysis/stability.hpp): one step
// on the linear test field y' = [[a, -b], [b, a]] y gives R(a + i b); a short run on the
// oscillator x'' = -x - 2 zeta x' gives the one-step map, hidden state included, as the
// shortest linear recurrence its steps obey.
#include "odestudy/analysis/stability/support.hpp"

namespace odestudy {

using stability::adaptive_reason;
using stability::kInf;
using stability::kNaN;

namespace {

// y' = [[a, -b], [b, a]] y: on y1 + i y2 the field is multiplication by z = a + i b.
class LinearField final : public Problem {
 public:
  LinearField() : Problem(Parameters()) {}
  void set(Complex z) { z_ = z; }
  std::string_view name() const override { return "linear-test-field"; }
  Vec initial_state() const override { return Vec::Unit(2, 0); }
  double default_t_end() const override { return 1.0; }
  bool has_jacobian() const override { return true; }

 protected:
  void eval_rhs(double /*t*/, CRef y, VRef dydt) const override {
    dydt[0] = z_.real() * y[0] - z_.imag() * y[1];
    dydt[1] = z_.imag() * y[0] + z_.real() * y[1];
  }
  void eval_jacobian(double /*t*/, CRef /*y*/, SpMat& J) const override {
    assign_dense(J, (Eigen::Matrix2d() << z_.real(), -z_.imag(), z_.imag(), z_.real()).finished());
  }

 private:
  Complex z_;
};

// x'' = -x - 2 zeta x' (omega = 1, unit mass), y = [x; v], from x = 1, v = 1/2.
class Oscillator final : public MechanicalProblem {
 public:
  explicit Oscillator(double zeta)
      : MechanicalProblem(Parameters()), zeta_(zeta), inverse_mass_(Vec::Ones(1)) {}
  std::string_view name() const override { return "oscillator"; }
  Vec initial_state() const override { return Vec::Unit(2, 0) + 0.5 * Vec::Unit(2, 1); }
  double default_t_end() const override { return 1.0; }
  std::optional<double> energy(CRef y) const override { return 0.5 * (y[1] * y[1] + y[0] * y[0]); }
  Eigen::Index dofs() const override { return 1; }
  const Vec& inverse_mass() const override { return inverse_mass_; }
  bool velocity_dependent() const override { return zeta_ != 0.0; }
  bool has_force_jacobians() const override { return true; }

 protected:
  void eval_force(double /*t*/, CRef x, CRef v, VRef f) const override {
    f[0] = -x[0] - 2.0 * zeta_ * v[0];
  }
  void eval_force_jacobians(double /*t*/, CRef /*x*/, CRef /*v*/, SpMat* K, SpMat* D,
                            Stiffness /*kind*/) const override {
    for (auto [M, value] : {std::pair{K, -1.0}, std::pair{D, -2.0 * zeta_}}) {
      if (M == nullptr) continue;
      M->resize(1, 1);
      M->setZero();
      M->insert(0, 0) = value;
    }
  }

 private:
  double zeta_;
  Vec inverse_mass_;
};
}  // namespace

struct AmplificationProbe::Impl {
  LinearField field;
  std::unique_ptr<Integrator> integrator;
  std::optional<std::string> not_applicable;
  Vec y;
};

AmplificationProbe::AmplificationProbe(const IntegratorEntry& method)
    : impl_(std::make_unique<Impl>()) {
  impl_->integrator = method.make(Parameters(method.options));
  impl_->not_applicable = method.info.adaptive ? adaptive_reason(method.info)
                                               : impl_->integrator->not_applicable(impl_->field);
}

AmplificationProbe::~AmplificationProbe() = default;

const std::optional<std::string>& AmplificationProbe::not_applicable() const {
  return impl_->not_applicable;
}

Complex AmplificationProbe::operator()(Complex z) {
  Impl& m = *impl_;
  m.field.set(z);
  m.y = m.field.initial_state();
  m.integrator->init(m.field, 0.0, m.y);
  StepStats stats;
  if (m.integrator->step(m.field, 0.0, 1.0, m.y, stats) != StepStatus::ok) return {kNaN, kNaN};
  return {m.y[0], m.y[1]};  // y = (Re R, Im R) after one step from (1, 0)
}

struct OscillatorProbe::Impl {
  explicit Impl(double zeta) : oscillator(zeta) {}
  Oscillator oscillator;
  std::unique_ptr<Integrator> integrator;
  std::optional<std::string> not_applicable;
};

OscillatorProbe::OscillatorProbe(const IntegratorEntry& method, double zeta)
    : impl_(std::make_unique<Impl>(zeta)) {
  impl_->integrator = method.make(Parameters(method.options));
  impl_->not_applicable = method.info.adaptive
                              ? adaptive_reason(method.info)
                              : impl_->integrator->not_applicable(impl_->oscillator);
}

OscillatorProbe::~OscillatorProbe() = default;

const std::optional<std::string>& OscillatorProbe::not_applicable() const {
  return impl_->not_applicable;
}

OneStepMap OscillatorProbe::operator()(double omega_h) {
  // Two start-up steps are left out (Verlet's Taylor start, velocity Verlet's first force);
  // nine states then fit recurrences up to degree 4 with room to spare.
  constexpr long kStartup = 2, kSteps = 10;
  std::vector<Vec> states;
  const RunResult r = integrate(impl_->oscillator, *impl_->integrator,
                                RunSpec{0.0, static_cast<double>(kSteps) * omega_h, kSteps},
                                [&](long k, double, const Vec& y) {
                                  if (k >= kStartup) states.push_back(y);
                                });
  OneStepMap map;
  if (r.status != RunStatus::ok) {
    map.growth = kInf;
    return map;
  }
  double first = 0.0, second = 0.0;
  for (std::size_t k = 0; k < states.size(); ++k) {
    double& half = 2 * k < states.size() ? first : second;
    half = std::max(half, states[k].norm());
  }
  map.growth = second / first;
  // A method that loses digits at large omega h reproduces its own map only to its round-off
  // (the linearized implicit Euler forms x + h v+ with h v+ ~ -x: relative error eps (omega h)^2);
  // such a sequence is still linear, to a looser tolerance.
  map.recurrence = fit_recurrence(states, 4);
  if (!map.recurrence) map.recurrence = fit_recurrence(states, 4, 1e-6);
  return map;
}
}  // namespace odestudy
