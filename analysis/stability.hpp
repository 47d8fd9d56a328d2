// Linear stability measured from the integrators' own step(), set beside the textbook theory.
//
// First-order methods: one step of size h = 1 on the linear test field
//
//   y' = [[a, -b], [b, a]] y,   eigenvalues a +- i b,   from y = (1, 0)
//
// returns (Re R(z), Im R(z)) for z = a + i b, since the field acts on y1 + i y2 as
// multiplication by z and a one-step method built from linear operations acts as
// multiplication by its amplification factor R(z). From R: the stability intervals on the
// negative real and the imaginary axis (largest s with |R| <= 1 + kAmplificationMargin on
// (0, s], found by marching a geometric grid and bisecting the first bracket to a relative
// 1e-12), and the boundary |R| = 1 of the stability region (rays from z = -1, every crossing
// bisected).
//
// Second-order methods (the x'' view): the oscillator x'' = -omega^2 x - 2 zeta omega x',
// one DOF, omega = 1. Verlet keeps the previous position and velocity Verlet the last force,
// so the state y = (x, v) that step() returns is not the whole state of the method, and the
// 2x2 map cannot be read off by stepping two basis vectors (each would restart the method).
// Instead one trajectory is run and, after the start-up step, the shortest linear recurrence
//
//   y_{k+d} = c_1 y_{k+d-1} + ... + c_d y_k
//
// that reproduces it is fitted by least squares (degree d = 1, 2, ...). For a linear method
// the sequence y_k = C A^k s_1 of its full internal state s satisfies the characteristic
// polynomial of A (Cayley-Hamilton), so the roots of lambda^d - c_1 lambda^{d-1} - ... - c_d
// are the eigenvalues of the true one-step map A, hidden state included (without damping the
// hidden state of both Verlet variants is a function of y and d = 2; with damping it is not
// and d = 3). For d <= 2 stability is decided from the coefficients (Jury: |c_2| <= 1 and
// |c_1| <= 1 - c_2, to kRecurrenceMargin), which stays accurate at the double root of
// omega h = 2; for d = 3 from the spectral radius of the roots.
//
// Lecture problems (measured on runs of the driver): the oscillation and divergence onsets on
// exponential decay, the radius growth on the rotating field, overshooting and explosion of
// the over-damped anchored spring, and the largest stable step of the explicit methods on the
// cloth against the prediction from the spectrum of M^-1 K (analysis/spectrum.hpp), by a
// step-limit study that another problem can run with points of its own (step_limit_rows).
// One file per study in analysis/stability/.
#pragma once

#include <complex>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "odestudy/analysis/spectrum.hpp"
#include "odestudy/integrators/registry.hpp"

namespace odestudy {

using Complex = std::complex<double>;

// |R(z)| <= 1 + kAmplificationMargin counts as stable: one step is exact to a few ulp, so the
// margin is the resolution of the measurement. A method with |R(iy)| = 1 + c y^p has a
// measured imaginary interval of (margin / c)^(1/p) where theory says 0 (1.4e-7 for explicit
// Euler, 5.3e-4 for the midpoint rule).
inline constexpr double kAmplificationMargin = 1e-14;
// Margin for the stability test of a fitted recurrence (its coefficients carry the least-squares
// error of the fit, ~1e-13 at omega h = 1e-3).
inline constexpr double kRecurrenceMargin = 1e-10;
// Probes reach |z| (or omega h) this far before a method is declared unconditionally stable.
inline constexpr double kUnconditionalProbe = 1e6;

// ---------------------------------------------------------------------------------------------
// Theory (textbook facts, not measurements).

struct StabilityTheory {
  // R(z) on y' = lambda y, z = h lambda: first-order one-step methods, and methods of the x''
  // view that act on a linear system y' = J y as y+ = R(h J) y (baraff-witkin).
  std::function<Complex(Complex)> amplification;
  // The dominant eigenvalue of the one-step map on x'' = -omega^2 x at omega h.
  std::function<Complex(double)> undamped_mode;
  // The largest omega h for which the method is stable on x'' = -omega^2 x - 2 zeta omega x'
  // (+inf: unconditionally), or nullopt where the table has no theory for that zeta.
  std::function<std::optional<double>(double zeta)> oscillator_limit;
  // Stability intervals on the negative real and the imaginary axis (first-order methods;
  // +inf: unconditionally stable).
  std::optional<double> real_interval, imaginary_interval;
};

// The theory of the named method, or nullptr when the table has none (adaptive methods, or
// methods it does not know).
const StabilityTheory* stability_theory(std::string_view integrator);

// The largest r with |R(r e^{i theta})| <= 1 + margin on (0, r] (+inf when up to
// kUnconditionalProbe it never exceeds it).
double theory_ray_limit(const std::function<Complex(Complex)>& R, double theta);

// ---------------------------------------------------------------------------------------------
// Search helpers.

struct OnsetSearch {
  double start = 1e-4;  // first grid point; the property is taken to be absent as s -> 0
  double bound = kUnconditionalProbe;
  double growth = 1.05;      // geometric grid factor
  double tolerance = 1e-12;  // bisection stops at a bracket narrower than tolerance * s
};

// The smallest s in (0, bound] at which `happens` holds, by marching the grid start * growth^j
// and bisecting the first bracket; nullopt when it holds nowhere on the grid. (An interval in
// which it holds that is narrower than a grid cell can be missed.)
std::optional<double> first_onset(const std::function<bool(double)>& happens,
                                  const OnsetSearch& search);

// The shortest linear recurrence y_{k+d} = sum_j c_j y_{k+d-j} reproducing a sequence of
// vectors (see the header comment), its characteristic roots and its relative residual.
struct Recurrence {
  int degree = 0;
  Vec coefficients;  // c_1 .. c_d
  std::vector<Complex> roots;
  double residual = 0.0;
  double spectral_radius() const;
  // The root of largest modulus (with Im >= 0 among a conjugate pair).
  Complex dominant() const;
  // Jury's test for d <= 2, the spectral radius for d > 2.
  bool stable(double margin) const;
};
// Fits degrees 1..max_degree and returns the first whose residual is <= tolerance; nullopt if
// none does or the sequence is too short or not finite.
std::optional<Recurrence> fit_recurrence(const std::vector<Vec>& states, int max_degree,
                                         double tolerance = 1e-9);

// What a mode's one-step eigenvalue lambda = exp(h s) means physically at omega h: the
// numerical frequency arg(lambda) / (omega h), the amplitude ratio |lambda|^(2 pi / omega h)
// over one exact period, and the damping ratio of the continuous oscillator with the same
// eigenvalue, zeta = -ln|lambda| / |ln lambda| (the log decrement per numerical period
// delta = -2 pi ln|lambda| / arg(lambda), zeta = delta / sqrt(4 pi^2 + delta^2)).
struct ModeResponse {
  double spectral_radius = 0.0;
  double frequency_ratio = 0.0;
  double amplitude_ratio = 0.0;
  double damping_ratio = 0.0;
};
ModeResponse mode_response(Complex lambda, double omega_h);

// ---------------------------------------------------------------------------------------------
// Probes that measure a method through its step().

// R(z) from one step on the linear test field.
class AmplificationProbe {
 public:
  explicit AmplificationProbe(const IntegratorEntry& method);
  ~AmplificationProbe();
  AmplificationProbe(const AmplificationProbe&) = delete;
  AmplificationProbe& operator=(const AmplificationProbe&) = delete;

  // Why the method cannot be probed (needs an x'' view, adaptive), or nullopt.
  const std::optional<std::string>& not_applicable() const;
  // R(z); NaN when the step fails (a Newton failure counts as unstable).
  Complex operator()(Complex z);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The one-step map of a method on the oscillator, measured from a short run.
struct OneStepMap {
  // nullopt when the run failed, or when its steps reproduce no linear map even to 1e-6 (a
  // method that loses digits at huge omega h): then `growth` decides.
  std::optional<Recurrence> recurrence;
  // max |y| over the second half of the run / max |y| over the first half (+inf: failed).
  double growth = 0.0;
  bool stable(double margin) const {
    return recurrence ? recurrence->stable(margin) : growth <= 1.0;
  }
};

// The one-step map on the oscillator (omega = 1, damping ratio zeta) at omega h.
class OscillatorProbe {
 public:
  explicit OscillatorProbe(const IntegratorEntry& method, double zeta = 0.0);
  ~OscillatorProbe();
  OscillatorProbe(const OscillatorProbe&) = delete;
  OscillatorProbe& operator=(const OscillatorProbe&) = delete;

  const std::optional<std::string>& not_applicable() const;
  // The map at omega h, from the steps after the start-up.
  OneStepMap operator()(double omega_h);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---------------------------------------------------------------------------------------------
// The largest stable step of a method on a mechanical problem, by bisection on real runs.

struct StepLimitOptions {
  double t_end = 1.0;           // every run covers [0, t_end] (steps = ceil(t_end / h))
  double energy_factor = 10.0;  // unstable: |E - E0| > energy_factor * energy scale
  double tolerance = 2e-3;      // relative width of the final bracket
};

struct StepLimit {
  std::optional<double> measured;   // largest stable h found (nullopt: see note)
  std::optional<double> predicted;  // theory: oscillator_limit(zeta_max) / omega_max
  bool predicted_unconditional = false;
  FastestMode mode;           // at the initial state
  double energy_scale = 0.0;  // max(|E0|, |f(x0, v0)|_1 diam(x0))
  long runs = 0;
  std::string note;
};

// A run counts as unstable when it fails, goes non-finite, or its energy departs from E0 by more
// than energy_factor times the energy scale S = max(|E0|, |f(x0, v0)|_1 diam(x0)) - the work
// the initial forces could do across the system; stable runs stay far below it, unstable ones
// grow past it exponentially. The bracket starts at the prediction (or 1/omega_max).
StepLimit largest_stable_step(const Problem& p, const IntegratorEntry& method,
                              const StepLimitOptions& options);

// The prediction largest_stable_step sets beside its bisection: oscillator_limit(zeta) / omega
// of the fastest mode (+inf: unconditionally stable; nullopt: the method has no such theory).
std::optional<double> predicted_step_limit(std::string_view integrator, const FastestMode& mode);

// ---------------------------------------------------------------------------------------------
// The report: rows of measured values beside theory, and region boundaries.

enum class StabilityTest { linear, oscillator, decay, rotating, spring, cloth, softbody };
std::string_view test_name(StabilityTest t);
std::optional<StabilityTest> parse_test(std::string_view name);
const std::vector<StabilityTest>& all_tests();

struct StabilityRow {
  std::string test;
  std::string integrator;
  std::string quantity;            // what was measured, e.g. "real-axis h*lambda", "omega*h", "dt"
  std::optional<double> measured;  // nullopt: unconditional, n/a, or never (see note)
  std::optional<double> theory;    // nullopt where theory gives none
  bool unconditional = false;      // measured: no onset up to the probe bound
  bool theory_unconditional = false;
  std::optional<double> ratio;  // measured / theory (step-limit studies)
  std::vector<std::pair<std::string, double>> parameters;
  std::string note;  // n/a reason, verdict, or how a number was obtained
};

struct StabilityOptions {
  bool quick = false;  // coarser grids and shorter sweeps
  // Called with a short description before each long piece of work (progress display).
  std::function<void(const std::string&)> progress;
};

// The rows of one test for one method (n/a rows say why).
std::vector<StabilityRow> stability_rows(StabilityTest test, const IntegratorEntry& method,
                                         const StabilityOptions& options);

// The boundary |R| = 1 of the stability region, as points z; empty when the method cannot be
// probed on the linear test field.
std::vector<Complex> stability_region(const IntegratorEntry& method,
                                      const StabilityOptions& options);

// ---------------------------------------------------------------------------------------------
// A step-limit study: largest_stable_step of an explicit method at several points of one
// registered problem, each beside its prediction oscillator_limit(zeta_max) / omega_max, and
// the exponents of dt_max in the quantities the points vary (least-squares slopes of log dt_max
// against log x, of the measurements and of the predictions). The cloth's sweep over ks and n
// is one (analysis/stability/cloth.cpp); another network problem brings its own points.

struct StepLimitFit {
  std::string quantity;  // the row's quantity, e.g. "exponent of dt_max in ks"
  std::string abscissa;  // the parameter x of the fit, e.g. "ks_structural"
  std::string note;      // what was fitted, and the theory
};

struct StepLimitPoint {
  std::vector<std::string> assignments;  // "name=value" for make_problem
  // The fits (indices into StepLimitStudy::fits) this point enters, when both its limit and
  // its prediction exist.
  std::vector<std::size_t> fits;
};

struct StepLimitStudy {
  StabilityTest test;
  std::string problem;                // a registered mechanical problem with energy
  std::vector<std::string> reported;  // parameters named in each row's quantity and parameters
  std::vector<StepLimitPoint> points;
  std::vector<StepLimitFit> fits;
  StepLimitOptions options;
};

// One row per point ("dt_max at name=value, ..." over `reported`) and one per fit; n/a rows for
// adaptive and implicit methods (the latter are unconditionally stable in theory). A method
// whose theory is unstable at every step (oscillator_limit(0) = 0) is not bisected on an
// undamped point: its row shows the prediction 0.
std::vector<StabilityRow> step_limit_rows(const StepLimitStudy& study,
                                          const IntegratorEntry& method,
                                          const StabilityOptions& options);

}  // namespace odestudy
