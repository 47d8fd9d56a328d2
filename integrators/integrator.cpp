#include "odestudy/integrators/integrator.hpp"

#include <fmt/format.h>

namespace odestudy {

std::string_view family_name(Family f) {
  switch (f) {
    case Family::explicit_rk:
      return "explicit";
    case Family::symplectic:
      return "symplectic";
    case Family::implicit:
      return "implicit";
    case Family::reference:
      return "reference";
    case Family::peer:
      return "peer";
  }
  return "?";
}

std::string_view status_name(StepStatus s) {
  switch (s) {
    case StepStatus::ok:
      return "ok";
    case StepStatus::diverged:
      return "diverged";
    case StepStatus::linear_solve_failed:
      return "linear-solve-failed";
    case StepStatus::nonlinear_solve_failed:
      return "newton-failed";
    case StepStatus::solver_error:
      return "solver-error";
  }
  return "?";
}

std::optional<std::string> requires_mechanical(const Problem& p, std::string_view method) {
  if (p.mechanical() != nullptr) return std::nullopt;
  return fmt::format(
      "{} integrates a second-order system M x'' = f(x, v); {} is a first-order equation "
      "with no such form",
      method, p.name());
}

}  // namespace odestudy
