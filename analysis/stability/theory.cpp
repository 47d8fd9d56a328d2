// The textbook stability facts of the methods (analysis/stability.hpp, "Theory"): stability
// functions R(z) of the one-step methods, the one-step maps of the Verlet family on the
// oscillator, and their limits on it. Facts, not measurements: the other files of this folder
// measure the methods and set these beside them.
#include <algorithm>
#include <cmath>

#include "odestudy/analysis/stability/support.hpp"

namespace odestudy {

namespace stability {

std::pair<Complex, Complex> oscillator_eigenvalues(double zeta) {
  const Complex root = std::sqrt(Complex(zeta * zeta - 1.0, 0.0));
  return {-zeta + root, -zeta - root};
}

}  // namespace stability

namespace {

using stability::kInf;
using stability::oscillator_eigenvalues;
using stability::unstable;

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

}  // namespace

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

}  // namespace odestudy
