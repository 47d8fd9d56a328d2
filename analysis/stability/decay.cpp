// Test `decay`: the lecture's explicit Euler on y' = -k y (k = 4), measured on runs of the
// driver: the step at which successive values start to change sign (theory: the first k h with
// R(-k h) < 0) and the step at which |y| starts to grow (theory: the real interval / k).
#include <fmt/format.h>

#include "odestudy/analysis/stability/support.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy::stability {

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

}  // namespace odestudy::stability
