// Test `oscillator`: a second-order (or implicit) method's one-step map on x'' = -x (omega = 1),
// measured from a short run (OscillatorProbe): the largest stable omega h, and at omega h =
// 0.1, 0.5, 1 the spectral radius, the frequency ratio and the amplitude ratio per period of
// its dominant eigenvalue beside theory.
#include <fmt/format.h>

#include "odestudy/analysis/stability/support.hpp"

namespace odestudy::stability {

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

}  // namespace odestudy::stability
