#include "odestudy/analysis/stability/support.hpp"

#include <fmt/format.h>

namespace odestudy::stability {

std::string adaptive_reason(const MethodInfo& info) {
  return fmt::format(
      "{} is adaptive: h is an output interval and the solver picks its own steps (and "
      "orders), so a fixed-step stability limit is not defined",
      info.name);
}

std::optional<std::string> not_measurable(const IntegratorEntry& method, const Problem& p) {
  if (method.info.adaptive) return adaptive_reason(method.info);
  return method.make(Parameters(method.options))->not_applicable(p);
}

bool unstable(Complex R) {
  return !(std::abs(R) <= 1.0 + kAmplificationMargin);
}

void Failures::record(const RunResult& r, double h) {
  if (r.status == RunStatus::failed && count++ == 0)
    first = fmt::format("at dt = {:.4g}: {}", h, r.message);
}

std::string Failures::note() const {
  return count == 0 ? std::string() : fmt::format("; {} runs failed, the first {}", count, first);
}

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

void set_theory(StabilityRow& row, std::optional<double> value, double scale) {
  if (!value) return;
  if (std::isinf(*value)) {
    row.theory_unconditional = true;
  } else {
    row.theory = *value * scale;
  }
}

void set_measured(StabilityRow& row, std::optional<double> onset, double scale) {
  if (onset) {
    row.measured = *onset * scale;
  } else {
    row.unconditional = true;
  }
}

OnsetSearch grid(const StabilityOptions& o, double start, bool runs) {
  OnsetSearch s;
  s.start = start;
  s.growth = runs ? (o.quick ? 1.3 : 1.1) : (o.quick ? 1.2 : 1.05);
  return s;
}

}  // namespace odestudy::stability
