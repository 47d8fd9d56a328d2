// Test `spring`: the over-damped anchored spring of the notes (ks = 10, m2 = 1, kd = 10,
// zeta = 1.58), measured on runs of the driver: the step at which the stretch overshoots below
// zero (theory: the closed-form discrete solution of R(z) in the eigenbasis) and the step at
// which the energy starts to grow (theory: the oscillator limit at zeta / omega).
#include <fmt/format.h>

#include "odestudy/analysis/spectrum.hpp"
#include "odestudy/analysis/stability/support.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy::stability {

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

}  // namespace odestudy::stability
