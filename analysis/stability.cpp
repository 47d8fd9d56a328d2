#include "odestudy/analysis/stability.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <stdexcept>

#include "odestudy/analysis/driver.hpp"
#include "odestudy/analysis/energy.hpp"
#include "odestudy/analysis/fit.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = std::numbers::pi;

// ---------------------------------------------------------------------------------------------
// Theory.

// 1 + z + z^2/2 + ... + z^p/p!: R(z) of every p-stage explicit Runge-Kutta method of order p
// (p <= 4).
Complex taylor_polynomial(Complex z, int order) {
  Complex term = 1.0, sum = 1.0;
  for (int j = 1; j <= order; ++j) {
    term *= z / static_cast<double>(j);
    sum += term;
  }
  return sum;
}

// The dominant root of lambda^2 - t lambda + 1, t = 2 - (omega h)^2: the one-step map of
// symplectic Euler, Stoermer-Verlet and velocity Verlet on x'' = -omega^2 x has trace t and
// determinant 1 (|lambda| = 1 for omega h <= 2; beyond, a real root below -1).
Complex symplectic_mode(double omega_h) {
  const double t = 2.0 - omega_h * omega_h;
  const double disc = t * t - 4.0;
  if (disc <= 0.0) return {0.5 * t, 0.5 * std::sqrt(-disc)};
  return {0.5 * (t - std::sqrt(disc)), 0.0};
}

// Implicit Euler on an undamped mode: 1 / (1 - i omega h).
Complex backward_mode(double omega_h) {
  return 1.0 / Complex(1.0, -omega_h);
}

// The eigenvalues of x'' + 2 zeta x' + x = 0 in first-order form (omega = 1).
std::pair<Complex, Complex> oscillator_eigenvalues(double zeta) {
  const Complex root = std::sqrt(Complex(zeta * zeta - 1.0, 0.0));
  return {-zeta + root, -zeta - root};
}

StabilityTheory first_order(const std::function<Complex(Complex)>& R, double real,
                            double imaginary) {
  StabilityTheory t;
  t.amplification = R;
  t.real_interval = real;
  t.imaginary_interval = imaginary;
  t.undamped_mode = [R](double omega_h) { return R(Complex(0.0, omega_h)); };
  // On the oscillator each eigenvalue s must satisfy |R(h omega s)| <= 1: omega h is limited by
  // the ray limit along arg(s) over |s| (the tabulated intervals on the two axes).
  t.oscillator_limit = [R, real, imaginary](double zeta) -> std::optional<double> {
    if (zeta == 0.0) return imaginary;
    double limit = kInf;
    const auto [s1, s2] = oscillator_eigenvalues(zeta);
    for (const Complex s : {s1, s2}) {
      const double along = s.imag() == 0.0 ? real : theory_ray_limit(R, std::arg(s));
      limit = std::min(limit, along / std::abs(s));
    }
    return limit;
  };
  return t;
}

StabilityTheory second_order(std::function<Complex(double)> mode,
                             std::function<std::optional<double>(double)> limit) {
  StabilityTheory t;
  t.undamped_mode = std::move(mode);
  t.oscillator_limit = std::move(limit);
  return t;
}

// Symplectic Euler on x'' = -omega^2 x - 2 zeta omega x' (u = omega h): the map
// [[1 - u^2, h (1 - 2 zeta u)], [-h omega^2, 1 - 2 zeta u]] has trace 2 - u^2 - 2 zeta u and
// determinant 1 - 2 zeta u; Jury's conditions give u <= 2 (sqrt(1 + zeta^2) - zeta) and
// zeta u <= 1.
std::optional<double> symplectic_euler_limit(double zeta) {
  const double jury = 2.0 * (std::sqrt(1.0 + zeta * zeta) - zeta);
  return zeta > 0.0 ? std::min(jury, 1.0 / zeta) : jury;
}

// Stoermer-Verlet and velocity Verlet: omega h <= 2 without damping; the table has no theory
// for their damped variants (both keep velocity-dependent hidden state).
std::optional<double> verlet_limit(double zeta) {
  if (zeta == 0.0) return 2.0;
  return std::nullopt;
}

const std::vector<std::pair<std::string_view, StabilityTheory>>& theory_table() {
  static const std::vector<std::pair<std::string_view, StabilityTheory>> table = [] {
    const auto euler = [](Complex z) { return 1.0 + z; };
    const auto rk2 = [](Complex z) { return taylor_polynomial(z, 2); };
    const auto rk4 = [](Complex z) { return taylor_polynomial(z, 4); };
    const auto backward = [](Complex z) { return 1.0 / (1.0 - z); };
    const auto trapezoid = [](Complex z) { return (1.0 + 0.5 * z) / (1.0 - 0.5 * z); };
    // RK4: the real root of |R(-x)| = 1 besides 0, and 2 sqrt 2 on the imaginary axis.
    constexpr double kRk4Real = 2.785293563405282;
    constexpr double kRk4Imaginary = 2.8284271247461903;
    const StabilityTheory rk4_theory = first_order(rk4, kRk4Real, kRk4Imaginary);
    const StabilityTheory verlet = second_order(symplectic_mode, verlet_limit);
    return std::vector<std::pair<std::string_view, StabilityTheory>>{
        {"explicit-euler", first_order(euler, 2.0, 0.0)},
        {"midpoint", first_order(rk2, 2.0, 0.0)},
        {"heun", first_order(rk2, 2.0, 0.0)},
        {"rk4", rk4_theory},
        {"arkode-rk4", rk4_theory},
        {"odeint-rk4", rk4_theory},
        {"implicit-euler", first_order(backward, kInf, kInf)},
        {"implicit-midpoint", first_order(trapezoid, kInf, kInf)},
        {"symplectic-euler", second_order(symplectic_mode, symplectic_euler_limit)},
        {"verlet", verlet},
        {"velocity-verlet", verlet},
        {"verlet-constrained", verlet},
        // Linearized implicit Euler with explicit dampers: implicit Euler on undamped modes.
        {"implicit-euler-cg", second_order(backward_mode,
                                           [](double zeta) -> std::optional<double> {
                                             if (zeta == 0.0) return kInf;
                                             return std::nullopt;
                                           })},
        // Baraff-Witkin is implicit Euler exactly on a linear system, dampers included: it
        // acts on the first-order form as R(h J) with R(z) = 1 / (1 - z).
        {"baraff-witkin", first_order(backward, kInf, kInf)},
    };
  }();
  return table;
}

// ---------------------------------------------------------------------------------------------
// The test problems.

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

std::string adaptive_reason(const MethodInfo& info) {
  return fmt::format(
      "{} is adaptive: h is an output interval and the solver picks its own steps (and "
      "orders), so a fixed-step stability limit is not defined",
      info.name);
}

// Why `method` cannot be measured on p, or nullopt.
std::optional<std::string> not_measurable(const IntegratorEntry& method, const Problem& p) {
  if (method.info.adaptive) return adaptive_reason(method.info);
  return method.make(Parameters(method.options))->not_applicable(p);
}

bool unstable(Complex R) {
  return !(std::abs(R) <= 1.0 + kAmplificationMargin);
}

// A run that fails (a solver error, not a blow-up) says nothing about the dynamics: it counts
// as neither diverging nor exploding, and the first one is reported.
struct Failures {
  long count = 0;
  std::string first;
  void record(const RunResult& r, double h) {
    if (r.status == RunStatus::failed && count++ == 0)
      first = fmt::format("at dt = {:.4g}: {}", h, r.message);
  }
  std::string note() const {
    return count == 0 ? std::string() : fmt::format("; {} runs failed, the first {}", count, first);
  }
};

// f with its results kept: the two onset searches of a test walk the same grid of runs.
template <class F>
auto memoized(F f) {
  using Result = decltype(f(0.0));
  return [f = std::move(f), seen = std::map<double, Result>()](double s) mutable {
    auto it = seen.find(s);
    if (it == seen.end()) it = seen.emplace(s, f(s)).first;
    return it->second;
  };
}

// ---------------------------------------------------------------------------------------------
// Rows.

StabilityRow make_row(StabilityTest test, const IntegratorEntry& method, std::string quantity) {
  StabilityRow r;
  r.test = std::string(test_name(test));
  r.integrator = method.info.name;
  r.quantity = std::move(quantity);
  return r;
}

StabilityRow na_row(StabilityTest test, const IntegratorEntry& method, std::string reason) {
  StabilityRow r = make_row(test, method, "n/a");
  r.note = std::move(reason);
  return r;
}

// A limit from theory: +inf means unconditional.
void set_theory(StabilityRow& row, std::optional<double> value, double scale = 1.0) {
  if (!value) return;
  if (std::isinf(*value)) {
    row.theory_unconditional = true;
  } else {
    row.theory = *value * scale;
  }
}

// A measured onset: none up to the probe bound means unconditional.
void set_measured(StabilityRow& row, std::optional<double> onset, double scale = 1.0) {
  if (onset) {
    row.measured = *onset * scale;
  } else {
    row.unconditional = true;
  }
}

// The onset grid: fine for one-step probes, coarser where every point is a run.
OnsetSearch grid(const StabilityOptions& o, double start, bool runs) {
  OnsetSearch s;
  s.start = start;
  s.growth = runs ? (o.quick ? 1.3 : 1.1) : (o.quick ? 1.2 : 1.05);
  return s;
}

const StabilityTheory* theory_of(const IntegratorEntry& method) {
  return stability_theory(method.info.name);
}

std::vector<StabilityRow> linear_rows(const IntegratorEntry& method, const StabilityOptions& o) {
  constexpr StabilityTest test = StabilityTest::linear;
  AmplificationProbe probe(method);
  if (probe.not_applicable()) return {na_row(test, method, *probe.not_applicable())};
  const StabilityTheory* theory = theory_of(method);
  std::vector<StabilityRow> rows;
  struct Axis {
    const char* quantity;
    Complex direction;
    std::optional<double> theory;
  };
  for (const Axis& axis : {Axis{"real-axis h*lambda", Complex(-1.0, 0.0),
                                theory ? theory->real_interval : std::nullopt},
                           Axis{"imaginary-axis h*lambda", Complex(0.0, 1.0),
                                theory ? theory->imaginary_interval : std::nullopt}}) {
    StabilityRow row = make_row(test, method, axis.quantity);
    set_measured(row, first_onset([&](double s) { return unstable(probe(s * axis.direction)); },
                                  grid(o, 1e-4, false)));
    set_theory(row, axis.theory);
    row.parameters = {{"margin", kAmplificationMargin}, {"probe_bound", kUnconditionalProbe}};
    row.note = "largest s with |R| <= 1 + margin on (0, s], R from one step on the linear field";
    rows.push_back(std::move(row));
  }
  if (theory && theory->amplification) {
    // The whole function, not only its intervals: 40 points on |z| <= 2.
    StabilityRow row = make_row(test, method, "max |R - R_theory| / max(1, |R_theory|)");
    double worst = 0.0;
    for (double radius : {0.25, 0.5, 1.0, 1.5, 2.0})
      for (int j = 0; j < 8; ++j) {
        const Complex z = std::polar(radius, kPi * j / 4.0);
        const Complex expected = theory->amplification(z);
        worst = std::max(worst, std::abs(probe(z) - expected) / std::max(1.0, std::abs(expected)));
      }
    row.measured = worst;
    row.theory = 0.0;
    row.parameters = {{"points", 40}, {"max_abs_z", 2.0}};
    row.note = "measured R(z) against the method's textbook stability function";
    rows.push_back(std::move(row));
  }
  return rows;
}

std::vector<StabilityRow> oscillator_rows(const IntegratorEntry& method,
                                          const StabilityOptions& o) {
  constexpr StabilityTest test = StabilityTest::oscillator;
  if (method.info.adaptive) return {na_row(test, method, adaptive_reason(method.info))};
  const bool second_order = AmplificationProbe(method).not_applicable().has_value();
  if (!second_order && method.info.family != Family::implicit)
    return {na_row(test, method,
                   "explicit first-order method: its oscillator limit is its imaginary "
                   "interval, measured in test linear")};
  OscillatorProbe probe(method);
  if (probe.not_applicable()) return {na_row(test, method, *probe.not_applicable())};
  const StabilityTheory* theory = theory_of(method);
  std::vector<StabilityRow> rows;

  StabilityRow limit = make_row(test, method, "omega*h");
  set_measured(
      limit, first_onset([&](double omega_h) { return !probe(omega_h).stable(kRecurrenceMargin); },
                         grid(o, 1e-3, false)));
  if (theory && theory->oscillator_limit) set_theory(limit, theory->oscillator_limit(0.0));
  limit.parameters = {
      {"zeta", 0.0}, {"margin", kRecurrenceMargin}, {"probe_bound", kUnconditionalProbe}};
  limit.note =
      "largest omega h with a stable one-step map (recurrence fitted to consecutive steps "
      "after the start-up; Jury's test)";
  rows.push_back(std::move(limit));

  for (double omega_h : {0.1, 0.5, 1.0}) {
    const auto map = probe(omega_h).recurrence;
    const std::optional<ModeResponse> measured =
        map ? std::optional(mode_response(map->dominant(), omega_h)) : std::nullopt;
    const std::optional<ModeResponse> expected =
        theory && theory->undamped_mode
            ? std::optional(mode_response(theory->undamped_mode(omega_h), omega_h))
            : std::nullopt;
    struct Quantity {
      const char* name;
      double ModeResponse::*field;
    };
    for (const Quantity& q :
         {Quantity{"spectral radius", &ModeResponse::spectral_radius},
          Quantity{"frequency ratio omega_num/omega", &ModeResponse::frequency_ratio},
          Quantity{"amplitude ratio per period", &ModeResponse::amplitude_ratio}}) {
      StabilityRow row =
          make_row(test, method, fmt::format("{} at omega*h = {:g}", q.name, omega_h));
      if (measured) row.measured = (*measured).*q.field;
      if (expected) row.theory = (*expected).*q.field;
      row.parameters = {{"omega_h", omega_h}, {"degree", map ? map->degree : 0.0}};
      if (!map) row.note = "the run failed or no recurrence of degree <= 4 fits it";
      rows.push_back(std::move(row));
    }
  }
  return rows;
}

std::vector<StabilityRow> decay_rows(const IntegratorEntry& method, const StabilityOptions& o) {
  constexpr StabilityTest test = StabilityTest::decay;
  constexpr double k = 4.0;
  auto decay = make_problem("exponential-decay", {fmt::format("k={}", k)});
  if (auto why = not_measurable(method, *decay)) return {na_row(test, method, *why)};
  auto integrator = method.make(Parameters(method.options));
  const long steps = o.quick ? 40 : 100;
  struct Outcome {
    bool oscillates = false;  // successive values change sign
    bool diverges = false;    // |y| grew over the second half of the run, or blew up
  };
  Failures failures;
  // A run of `steps` steps of h = s / k.
  auto run = memoized([&](double s) {
    Outcome out;
    double previous = 0.0, half = 0.0, last = 0.0;
    const double h = s / k;
    const RunResult r = integrate(*decay, *integrator, RunSpec{0.0, steps * h, steps},
                                  [&](long j, double, const Vec& y) {
                                    if (j > 0 && y[0] * previous < 0.0) out.oscillates = true;
                                    previous = y[0];
                                    if (j == steps / 2) half = std::abs(y[0]);
                                    last = std::abs(y[0]);
                                  });
    failures.record(r, h);
    out.diverges = r.status == RunStatus::diverged || last > half;
    return out;
  });
  const StabilityTheory* theory = theory_of(method);
  std::vector<StabilityRow> rows;

  StabilityRow oscillation = make_row(test, method, "dt (oscillation onset)");
  set_measured(oscillation,
               first_onset([&](double s) { return run(s).oscillates; }, grid(o, 1e-3, true)),
               1.0 / k);
  if (theory && theory->amplification) {
    // Theory: the first h at which R(-k h) < 0.
    const auto onset =
        first_onset([&](double s) { return theory->amplification(Complex(-s, 0.0)).real() < 0.0; },
                    grid(o, 1e-3, true));
    set_theory(oscillation, onset ? *onset : kInf, 1.0 / k);
  }
  oscillation.note =
      "sign change of successive values; theory: first k h with R(-k h) < 0; "
      "unconditional: never (probed to k h = 1e6)";

  StabilityRow divergence = make_row(test, method, "dt (divergence onset)");
  set_measured(divergence,
               first_onset([&](double s) { return run(s).diverges; }, grid(o, 1e-3, true)),
               1.0 / k);
  if (theory) set_theory(divergence, theory->real_interval, 1.0 / k);
  divergence.note = "|y| grows over the second half of the run; theory: real interval / k";

  for (StabilityRow* row : {&oscillation, &divergence}) {
    row->parameters = {{"k", k}, {"steps", static_cast<double>(steps)}};
    row->note += failures.note();
    rows.push_back(std::move(*row));
  }
  return rows;
}

std::vector<StabilityRow> rotating_rows(const IntegratorEntry& method, const StabilityOptions& o) {
  constexpr StabilityTest test = StabilityTest::rotating;
  auto field = make_problem("rotating-field", {"omega=1"});
  if (auto why = not_measurable(method, *field)) return {na_row(test, method, *why)};
  auto integrator = method.make(Parameters(method.options));
  const StabilityTheory* theory = theory_of(method);
  // Ten revolutions, or fewer when that would take more than max_steps (Euler's growth
  // (omega h)^2 / 2 per step still stands far above round-off then).
  const double revolutions = 20.0 * kPi;
  const long max_steps = o.quick ? 2000 : 10000;
  const std::vector<double> sweep = o.quick ? std::vector<double>{2.5, 1.0, 0.1, 0.01}
                                            : std::vector<double>{2.5, 1.0, 0.5, 0.1, 0.01, 0.001};
  const auto verdict = [](Behaviour b) {
    return b == Behaviour::growing ? "outward" : b == Behaviour::decaying ? "inward" : "bounded";
  };
  std::vector<StabilityRow> rows;
  int outward = 0, outward_theory = 0;
  for (double nominal : sweep) {
    const long steps = std::min(max_steps, std::lround(revolutions / nominal));
    const double t_end = static_cast<double>(steps) * nominal;
    const double h = nominal;
    Trend trend(0.0, t_end);
    double log_r = 0.0, t_last = 0.0;
    const RunResult r = integrate(*field, *integrator, RunSpec{0.0, t_end, steps},
                                  [&](long, double t, const Vec& y) {
                                    log_r = std::log(y.norm());
                                    trend.add(t, log_r);
                                    t_last = t;
                                  });
    const double floor = roundoff_floor(steps);
    const Behaviour measured =
        r.status == RunStatus::diverged ? Behaviour::growing : trend.behaviour(floor);
    StabilityRow row = make_row(test, method, "log(r(T))/T");
    if (t_last > 0.0) row.measured = log_r / t_last;
    row.parameters = {{"dt", h}, {"omega_h", h}, {"t_end", t_end}};
    row.note = fmt::format("measured: {}", verdict(measured));
    outward += measured == Behaviour::growing;
    if (theory && theory->undamped_mode) {
      // The radius of the exact linear map grows by |lambda| a step.
      const double per_step = std::log(std::abs(theory->undamped_mode(h)));
      row.theory = per_step / h;
      const double total = per_step * static_cast<double>(steps);
      const Behaviour expected = total > floor    ? Behaviour::growing
                                 : total < -floor ? Behaviour::decaying
                                                  : Behaviour::bounded;
      outward_theory += expected == Behaviour::growing;
      row.note += fmt::format("; theory: {}", verdict(expected));
    }
    if (r.status != RunStatus::ok) row.note += "; " + r.message;
    rows.push_back(std::move(row));
  }
  StabilityRow summary = make_row(test, method, "fraction of dt spiralling outward");
  const auto n = static_cast<double>(sweep.size());
  summary.measured = outward / n;
  if (theory && theory->undamped_mode) summary.theory = outward_theory / n;
  summary.parameters = {{"dt_count", n}, {"max_steps", static_cast<double>(max_steps)}};
  summary.note = outward == static_cast<int>(sweep.size())
                     ? "spirals outward at every step size"
                     : "does not spiral outward at every step size";
  rows.push_back(std::move(summary));
  return rows;
}

std::vector<StabilityRow> spring_rows(const IntegratorEntry& method, const StabilityOptions& o) {
  constexpr StabilityTest test = StabilityTest::spring;
  // ks = 10, m2 = 1, kd = 10: zeta = kd / (2 sqrt(ks m2)) = 1.58, over-damped: the exact stretch
  // decays from 0.5 to 0 without changing sign.
  auto spring = make_problem("damped-spring", {"anchored=true", "spin=0", "kd=10"});
  if (auto why = not_measurable(method, *spring)) return {na_row(test, method, *why)};
  auto integrator = method.make(Parameters(method.options));
  const FastestMode mode = fastest_mode(*spring);
  const double zeta = mode.damping_ratio();
  const auto [s_slow, s_fast] = oscillator_eigenvalues(zeta);  // in units of omega
  const double rate = std::abs(s_fast) * mode.omega;           // |s_fast| [1/s]
  const double l0 = spring->parameters().real("l0");
  const double e0 = spring->parameters().real("stretch");
  const long steps = o.quick ? 80 : 200;
  // Positions near l0 carry round-off ~ eps l0: a sign change of the stretch, or a growth of
  // the energy, below these levels is noise, not overshooting or explosion.
  const double visible = 1e-3 * std::abs(e0);
  const double energy_floor = 1e-12 * *spring->energy(spring->initial_state());
  struct Outcome {
    bool overshoots = false;  // the stretch falls below -visible
    bool explodes = false;    // the energy grew over the second half, or the state blew up
  };
  Failures failures;
  auto run = memoized([&](double x) {
    Outcome out;
    const double h = x / rate;
    double half = 0.0, last = 0.0;
    const RunResult r = integrate(
        *spring, *integrator, RunSpec{0.0, steps * h, steps}, [&](long j, double, const Vec& y) {
          const double stretch = (y.segment<3>(3) - y.segment<3>(0)).norm() - l0;
          if (stretch < -visible) out.overshoots = true;
          if (j == steps / 2) half = *spring->energy(y);
          last = *spring->energy(y);
        });
    failures.record(r, h);
    out.explodes = r.status == RunStatus::diverged || (last > half && last > energy_floor);
    return out;
  });
  const StabilityTheory* theory = theory_of(method);
  const OnsetSearch search = grid(o, 1e-3, true);

  StabilityRow overshoot = make_row(test, method, "dt (overshoot onset)");
  set_measured(overshoot, first_onset([&](double x) { return run(x).overshoots; }, search),
               1.0 / rate);
  if (theory && theory->amplification) {
    // The discrete solution of a first-order method is exact in closed form: in the
    // eigenbasis of the linear system the stretch is e_k = c1 R(h s1)^k + c2 R(h s2)^k, with
    // c1 + c2 = e0 and c1 s1 + c2 s2 = 0 (at rest initially).
    const double s1 = s_slow.real(), s2 = s_fast.real();
    const double c1 = e0 * s2 / (s2 - s1), c2 = -e0 * s1 / (s2 - s1);
    const auto onset = first_onset(
        [&](double x) {
          const double h = x / std::abs(s2);  // in units of 1/omega
          const double R1 = theory->amplification(h * s1).real();
          const double R2 = theory->amplification(h * s2).real();
          double p1 = 1.0, p2 = 1.0;
          for (long j = 1; j <= steps; ++j) {
            p1 *= R1;
            p2 *= R2;
            if (c1 * p1 + c2 * p2 < -visible) return true;
          }
          return false;
        },
        search);
    set_theory(overshoot, onset ? *onset : kInf, 1.0 / rate);
  }
  overshoot.note =
      "the stretch |x2 - x1| - l0 falls below -1e-3 of the initial stretch within "
      "the run; theory: the closed-form discrete solution of the method's R(z)";

  StabilityRow explosion = make_row(test, method, "dt (explosion onset)");
  set_measured(explosion, first_onset([&](double x) { return run(x).explodes; }, search),
               1.0 / rate);
  if (theory && theory->oscillator_limit)
    set_theory(explosion, theory->oscillator_limit(zeta), 1.0 / mode.omega);
  explosion.note =
      "the energy grows over the second half of the run (above 1e-12 E0); theory: "
      "the method's limit on the damped oscillator";

  std::vector<StabilityRow> rows;
  for (StabilityRow* row : {&overshoot, &explosion}) {
    row->parameters = {{"ks", spring->parameters().real("ks")},
                       {"kd", spring->parameters().real("kd")},
                       {"zeta", zeta},
                       {"omega", mode.omega},
                       {"steps", static_cast<double>(steps)}};
    row->note += failures.note();
    rows.push_back(std::move(*row));
  }
  return rows;
}

// One point of the cloth's step-limit sweep.
struct ClothPoint {
  double stiffness_factor = 1.0;  // times the default ks_structural, ks_shear, ks_bend
  long n = 10;
  double kd = 0.0;
};

std::vector<std::string> cloth_assignments(const ClothPoint& c) {
  const Parameters defaults(find_problem("cloth")->parameters);
  std::vector<std::string> a = {fmt::format("n={}", c.n), fmt::format("kd={}", c.kd)};
  for (const char* name : {"ks_structural", "ks_shear", "ks_bend"})
    a.push_back(fmt::format("{}={}", name, c.stiffness_factor * defaults.real(name)));
  return a;
}

std::vector<StabilityRow> cloth_rows(const IntegratorEntry& method, const StabilityOptions& o) {
  constexpr StabilityTest test = StabilityTest::cloth;
  if (find_problem("cloth") == nullptr)
    return {na_row(test, method, "problem cloth is not registered")};
  if (method.info.adaptive) return {na_row(test, method, adaptive_reason(method.info))};
  if (method.info.family == Family::implicit)
    return {na_row(test, method,
                   "implicit method: unconditionally stable in theory, the largest step is "
                   "not bisected")};
  auto base = make_problem("cloth", cloth_assignments({}));
  if (auto why = not_measurable(method, *base)) return {na_row(test, method, *why)};
  const StabilityTheory* theory = theory_of(method);
  StepLimitOptions limit_options;
  limit_options.t_end = o.quick ? 0.25 : 1.0;

  std::vector<ClothPoint> points;
  for (double f :
       o.quick ? std::vector<double>{0.1, 0.3, 1.0} : std::vector<double>{0.1, 0.3, 1.0, 3.0})
    points.push_back({f, 10, 0.0});
  for (long n : o.quick ? std::vector<long>{6} : std::vector<long>{6, 14})
    points.push_back({1.0, n, 0.0});
  points.push_back({1.0, 10, 1.0});  // the default dampers

  std::vector<StabilityRow> rows;
  std::vector<double> ks, ks_measured, ks_predicted, n_values, n_measured, n_predicted;
  for (const ClothPoint& c : points) {
    const auto assignments = cloth_assignments(c);
    auto cloth = make_problem("cloth", assignments);
    if (o.progress)
      o.progress(fmt::format("cloth {}: {}", method.info.name, fmt::join(assignments, " ")));
    const double ks_structural = cloth->parameters().real("ks_structural");
    StabilityRow row = make_row(
        test, method,
        fmt::format("dt_max at ks_structural={:g}, n={}, kd={:g}", ks_structural, c.n, c.kd));
    const StepLimit limit = [&] {
      const bool hopeless =
          c.kd == 0.0 && theory && theory->oscillator_limit && theory->oscillator_limit(0.0) == 0.0;
      if (!hopeless) return largest_stable_step(*cloth, method, limit_options);
      StepLimit none;
      none.mode = fastest_mode(*cloth);
      none.predicted = 0.0;
      none.note =
          "theory: |R(i y)| > 1 for every y > 0, unstable at every step on the undamped "
          "cloth; not bisected";
      return none;
    }();
    row.measured = limit.measured;
    row.theory = limit.predicted;
    row.theory_unconditional = limit.predicted_unconditional;
    if (limit.measured && limit.predicted && *limit.predicted > 0.0)
      row.ratio = *limit.measured / *limit.predicted;
    row.parameters = {{"ks_structural", ks_structural},
                      {"n", static_cast<double>(c.n)},
                      {"kd", c.kd},
                      {"omega_max", limit.mode.omega},
                      {"zeta_max", limit.mode.damping_ratio()},
                      {"t_end", limit_options.t_end},
                      {"energy_factor", limit_options.energy_factor},
                      {"energy_scale", limit.energy_scale}};
    row.note = limit.note.empty() ? fmt::format(
                                        "prediction: oscillator limit at zeta_max / "
                                        "omega_max ({}); {} runs",
                                        limit.mode.method, limit.runs)
                                  : limit.note;
    if (limit.measured && limit.predicted && c.kd == 0.0) {
      if (c.n == 10) {
        ks.push_back(ks_structural);
        ks_measured.push_back(*limit.measured);
        ks_predicted.push_back(*limit.predicted);
      }
      if (c.stiffness_factor == 1.0) {
        n_values.push_back(static_cast<double>(c.n));
        n_measured.push_back(*limit.measured);
        n_predicted.push_back(*limit.predicted);
      }
    }
    rows.push_back(std::move(row));
  }
  // h_max ~ ks^p and ~ n^q, fitted to the measurements and to the predictions.
  const auto exponent_row = [&](const char* quantity, const std::vector<double>& x,
                                const std::vector<double>& measured,
                                const std::vector<double>& predicted, const char* theory_note) {
    StabilityRow row = make_row(test, method, quantity);
    if (auto f = fit_loglog(x, measured)) row.measured = f->slope;
    if (auto f = fit_loglog(x, predicted)) row.theory = f->slope;
    row.parameters = {{"points", static_cast<double>(x.size())}};
    row.note = x.size() < 2 ? "fewer than two measured points" : theory_note;
    rows.push_back(std::move(row));
  };
  exponent_row("exponent of dt_max in ks", ks, ks_measured, ks_predicted,
               "least-squares slope of log dt_max vs log ks_structural (all three ks scaled "
               "together, n = 10, kd = 0); theory: the same fit of the predictions (-1/2)");
  exponent_row("exponent of dt_max in n", n_values, n_measured, n_predicted,
               "slope of log dt_max vs log n (default ks, kd = 0); theory: the same fit of the "
               "predictions");
  return rows;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

const StabilityTheory* stability_theory(std::string_view integrator) {
  for (const auto& [name, theory] : theory_table())
    if (name == integrator) return &theory;
  return nullptr;
}

double theory_ray_limit(const std::function<Complex(Complex)>& R, double theta) {
  const Complex direction = std::polar(1.0, theta);
  const auto onset = first_onset([&](double r) { return unstable(R(r * direction)); }, {});
  return onset.value_or(kInf);
}

std::optional<double> first_onset(const std::function<bool(double)>& happens,
                                  const OnsetSearch& search) {
  double lo = 0.0;
  for (double s = search.start; s <= search.bound; s *= search.growth) {
    if (!happens(s)) {
      lo = s;
      continue;
    }
    double hi = s;
    while (hi - lo > search.tolerance * hi) {
      const double mid = 0.5 * (lo + hi);
      (happens(mid) ? hi : lo) = mid;
    }
    return 0.5 * (lo + hi);
  }
  return std::nullopt;
}

double Recurrence::spectral_radius() const {
  double r = 0.0;
  for (const Complex& z : roots) r = std::max(r, std::abs(z));
  return r;
}

Complex Recurrence::dominant() const {
  Complex best = 0.0;
  for (const Complex& z : roots) {
    const double gap = std::abs(z) - std::abs(best);
    if (gap > 1e-12 * std::abs(best) || (gap >= -1e-12 * std::abs(best) && z.imag() > best.imag()))
      best = z;
  }
  return best;
}

bool Recurrence::stable(double margin) const {
  if (degree == 1) return std::abs(coefficients[0]) <= 1.0 + margin;
  if (degree == 2) {
    // lambda^2 + a1 lambda + a0 with a1 = -c1, a0 = -c2 has both roots in the closed unit disc
    // iff |a0| <= 1 and |a1| <= 1 + a0 (Jury).
    const double c1 = coefficients[0], c2 = coefficients[1];
    return std::abs(c2) <= 1.0 + margin && std::abs(c1) <= 1.0 - c2 + margin;
  }
  // Roots of higher degree carry errors of order sqrt(margin) near a multiple root.
  return spectral_radius() <= 1.0 + std::sqrt(margin);
}

std::optional<Recurrence> fit_recurrence(const std::vector<Vec>& states, int max_degree,
                                         double tolerance) {
  if (states.empty()) return std::nullopt;
  for (const Vec& s : states)
    if (!s.allFinite()) return std::nullopt;
  const Eigen::Index m = states.front().size();
  const auto count = static_cast<Eigen::Index>(states.size());
  for (int d = 1; d <= max_degree; ++d) {
    const Eigen::Index equations = (count - d) * m;
    if (equations < d + 2) break;
    // Row k, component i: y_{k+d,i} = sum_j c_j y_{k+d-j,i}, scaled by the size of the states
    // it involves, so that a growing or decaying sequence weighs every step alike.
    Eigen::MatrixXd A(equations, d);
    Vec b(equations);
    Eigen::Index row = 0;
    for (Eigen::Index k = 0; k + d < count; ++k) {
      double scale = 0.0;
      for (int j = 0; j <= d; ++j)
        scale = std::max(scale, states[static_cast<std::size_t>(k + j)].lpNorm<Eigen::Infinity>());
      if (scale == 0.0) scale = 1.0;
      for (Eigen::Index i = 0; i < m; ++i, ++row) {
        for (int j = 1; j <= d; ++j)
          A(row, j - 1) = states[static_cast<std::size_t>(k + d - j)][i] / scale;
        b[row] = states[static_cast<std::size_t>(k + d)][i] / scale;
      }
    }
    const Vec c = A.colPivHouseholderQr().solve(b);
    const double norm = b.norm();
    const double residual = norm > 0.0 ? (A * c - b).norm() / norm : 0.0;
    if (!(residual <= tolerance)) continue;
    Recurrence r;
    r.degree = d;
    r.coefficients = c;
    r.residual = residual;
    // Roots of lambda^d - c_1 lambda^{d-1} - ... - c_d: eigenvalues of the companion matrix.
    Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(d, d);
    companion.row(0) = c.transpose();
    for (int j = 1; j < d; ++j) companion(j, j - 1) = 1.0;
    const Eigen::EigenSolver<Eigen::MatrixXd> solver(companion, false);
    for (Eigen::Index j = 0; j < d; ++j) r.roots.push_back(solver.eigenvalues()[j]);
    return r;
  }
  return std::nullopt;
}

ModeResponse mode_response(Complex lambda, double omega_h) {
  ModeResponse r;
  r.spectral_radius = std::abs(lambda);
  const double decay = std::log(r.spectral_radius);  // ln |lambda| per step
  const double phase = std::abs(std::arg(lambda));   // radians per step
  r.frequency_ratio = phase / omega_h;
  r.amplitude_ratio = std::exp(decay * 2.0 * kPi / omega_h);
  const double magnitude = std::hypot(decay, phase);                  // |ln lambda|
  r.damping_ratio = magnitude > 0.0 ? 0.0 - decay / magnitude : 0.0;  // 0 - x: no -0
  return r;
}

// ---------------------------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------------------------

namespace {

// max(|E0|, |f(x0, v0)|_1 diam(x0)): the work the initial forces could do across the system.
double energy_scale(const Problem& p, double e0) {
  const MechanicalSystem& m = *p.mechanical();
  const Eigen::Index n = m.dofs();
  Vec x(n), v(n), f(n);
  m.split(p.initial_state(), x, v);
  m.force(0.0, x, v, f);
  double diameter = x.maxCoeff() - x.minCoeff();
  if (n % 3 == 0) {  // particles in 3D: the diagonal of their bounding box
    const Eigen::Map<const Eigen::Matrix<double, 3, Eigen::Dynamic>> points(x.data(), 3, n / 3);
    diameter = (points.rowwise().maxCoeff() - points.rowwise().minCoeff()).norm();
  }
  return std::max(std::abs(e0), f.lpNorm<1>() * diameter);
}

}  // namespace

StepLimit largest_stable_step(const Problem& p, const IntegratorEntry& method,
                              const StepLimitOptions& options) {
  StepLimit out;
  out.mode = fastest_mode(p);
  if (const StabilityTheory* theory = stability_theory(method.info.name);
      theory != nullptr && theory->oscillator_limit) {
    if (const auto limit = theory->oscillator_limit(out.mode.damping_ratio())) {
      if (std::isinf(*limit)) {
        out.predicted_unconditional = true;
      } else {
        out.predicted = *limit / out.mode.omega;
      }
    }
  }
  const auto e0 = p.energy(p.initial_state());
  if (!e0) throw std::invalid_argument(std::string(p.name()) + " has no energy");
  out.energy_scale = energy_scale(p, *e0);
  if (out.energy_scale == 0.0 || out.mode.omega == 0.0) {
    out.note = "the initial state is an equilibrium without stiffness; nothing to destabilize";
    return out;
  }
  const double bound = options.energy_factor * out.energy_scale;
  auto integrator = method.make(Parameters(method.options));
  const auto unstable_at = [&](double h) {
    ++out.runs;
    const auto steps = static_cast<long>(std::ceil(options.t_end / h));
    double worst = 0.0;
    const RunResult r = integrate(
        p, *integrator, RunSpec{0.0, static_cast<double>(steps) * h, steps},
        [&](long, double, const Vec& y) { worst = std::max(worst, std::abs(*p.energy(y) - *e0)); });
    return r.status != RunStatus::ok || !(worst <= bound);
  };
  // Bracket [lo, hi] (lo stable, hi unstable) by halving or doubling from the prediction.
  constexpr int kMaxBracketSteps = 20;
  const double guess =
      out.predicted && *out.predicted > 0.0 ? *out.predicted : 1.0 / out.mode.omega;
  double lo = guess, hi = guess;
  if (unstable_at(guess)) {
    for (lo = guess / 2.0; unstable_at(lo); lo /= 2.0) {
      hi = lo;
      if (guess / lo > std::exp2(kMaxBracketSteps)) {
        out.note = fmt::format("unstable down to dt = {:.3g}", lo);
        return out;
      }
    }
  } else {
    for (hi = 2.0 * guess; !unstable_at(hi); hi *= 2.0) {
      lo = hi;
      if (hi / guess > std::exp2(kMaxBracketSteps)) {
        out.note = fmt::format("stable up to dt = {:.3g}", lo);
        return out;
      }
    }
  }
  while (hi - lo > options.tolerance * lo) {
    const double mid = 0.5 * (lo + hi);
    (unstable_at(mid) ? hi : lo) = mid;
  }
  out.measured = lo;
  return out;
}

// ---------------------------------------------------------------------------------------------

std::string_view test_name(StabilityTest t) {
  switch (t) {
    case StabilityTest::linear:
      return "linear";
    case StabilityTest::oscillator:
      return "oscillator";
    case StabilityTest::decay:
      return "decay";
    case StabilityTest::rotating:
      return "rotating";
    case StabilityTest::spring:
      return "spring";
    case StabilityTest::cloth:
      return "cloth";
  }
  return "?";
}

const std::vector<StabilityTest>& all_tests() {
  static const std::vector<StabilityTest> tests = {StabilityTest::linear, StabilityTest::oscillator,
                                                   StabilityTest::decay,  StabilityTest::rotating,
                                                   StabilityTest::spring, StabilityTest::cloth};
  return tests;
}

std::optional<StabilityTest> parse_test(std::string_view name) {
  for (StabilityTest t : all_tests())
    if (test_name(t) == name) return t;
  return std::nullopt;
}

std::vector<StabilityRow> stability_rows(StabilityTest test, const IntegratorEntry& method,
                                         const StabilityOptions& options) {
  switch (test) {
    case StabilityTest::linear:
      return linear_rows(method, options);
    case StabilityTest::oscillator:
      return oscillator_rows(method, options);
    case StabilityTest::decay:
      return decay_rows(method, options);
    case StabilityTest::rotating:
      return rotating_rows(method, options);
    case StabilityTest::spring:
      return spring_rows(method, options);
    case StabilityTest::cloth:
      return cloth_rows(method, options);
  }
  return {};
}

std::vector<Complex> stability_region(const IntegratorEntry& method,
                                      const StabilityOptions& options) {
  AmplificationProbe probe(method);
  if (probe.not_applicable()) return {};
  // Rays from z = -1, inside the region of every consistent method here; along each ray every
  // change of stability between samples is bisected to a boundary point.
  const Complex center(-1.0, 0.0);
  const int rays = options.quick ? 32 : 96;
  const double radius = 6.0, step = options.quick ? 0.1 : 0.03;
  std::vector<Complex> boundary;
  for (int j = 0; j < rays; ++j) {
    const Complex direction = std::polar(1.0, 2.0 * kPi * j / rays);
    const auto unstable_at = [&](double r) { return unstable(probe(center + r * direction)); };
    bool previous = unstable_at(0.0);
    const auto samples = static_cast<int>(std::lround(radius / step));
    for (int i = 1; i <= samples; ++i) {
      const double r = step * i;
      const bool now = unstable_at(r);
      if (now == previous) continue;
      double lo = r - step, hi = r;  // unstable_at(lo) == previous
      while (hi - lo > 1e-12) {
        const double mid = 0.5 * (lo + hi);
        (unstable_at(mid) == previous ? lo : hi) = mid;
      }
      boundary.push_back(center + 0.5 * (lo + hi) * direction);
      previous = now;
    }
  }
  return boundary;
}

}  // namespace odestudy
