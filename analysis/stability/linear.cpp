// Test `linear`: a first-order method's stability function R(z), measured from one step of size
// h = 1 on y' = [[a, -b], [b, a]] y (AmplificationProbe): the stability intervals on the
// negative real and the imaginary axis beside the textbook ones, R against the textbook R on
// |z| <= 2, and the boundary |R| = 1 of the stability region.
#include <fmt/format.h>

#include <algorithm>

#include "odestudy/analysis/stability/support.hpp"

namespace odestudy::stability {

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

}  // namespace odestudy::stability

namespace odestudy {

using stability::kPi;
using stability::unstable;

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
