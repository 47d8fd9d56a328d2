#include "odestudy/integrators/sundials/sundials_support.hpp"

#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <cvode/cvode_ls.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace odestudy::sundials {

namespace {

// The *GetReturnFlagName functions return a malloc'ed string that the caller frees.
std::string take_name(char* name) {
  if (name == nullptr) return "unknown flag";
  std::string out(name);
  std::free(name);
  return out;
}

}  // namespace

std::string flag_name(Module module, int flag) {
  switch (module) {
    case Module::cvode:
      return take_name(CVodeGetReturnFlagName(flag));
    case Module::cvode_ls:
      return take_name(CVodeGetLinReturnFlagName(flag));
    case Module::arkode:
      return take_name(ERKStepGetReturnFlagName(flag));
    case Module::other:
      break;
  }
  return fmt::format("flag {}", flag);
}

std::string flag_message(Module module, std::string_view call, int flag) {
  if (module == Module::other) return fmt::format("{} failed: flag {}", call, flag);
  return fmt::format("{} failed: {} ({})", call, flag_name(module, flag), flag);
}

void check_flag(Module module, std::string_view call, int flag) {
  if (flag < 0) throw SundialsError(flag_message(module, call, flag));
}

Context make_context() {
  SUNContext context = nullptr;
  check_flag(Module::other, "SUNContext_Create", SUNContext_Create(nullptr, &context));
  return Context(context);
}

Vector make_vector(Eigen::Index size, SUNContext context) {
  return Vector(
      check_created(N_VNew_Serial(static_cast<sunindextype>(size), context), "N_VNew_Serial"));
}

int rhs_callback(double t, N_Vector y, N_Vector ydot, void* binding) {
  const auto& b = *static_cast<const RhsBinding*>(binding);
  auto dydt = view(ydot);
  b.problem->rhs(t, view(y), dydt);
  // A positive return value asks the solver to retry with a smaller step.
  return b.flag_nonfinite && !dydt.allFinite() ? 1 : 0;
}

void ErrorLog::handler(int code, const char* module, const char* function, char* message,
                       void* log) {
  if (code > 0) return;  // CV_WARNING / ARK_WARNING
  static_cast<ErrorLog*>(log)->last_error = fmt::format("[{} {}] {}", module, function, message);
}

bool Continuation::continues(double t, double h, CRef y) const {
  if (!valid_ || y.size() != y_.size()) return false;
  // direction 0: no step yet since init(), either way continues.
  if (direction_ != 0.0 && (h > 0.0) != (direction_ > 0.0)) return false;
  // A few ulps of the larger time: t0 + k h and (t0 + (k-1) h) + h agree to that.
  constexpr double eps = std::numeric_limits<double>::epsilon();
  const double slack = 8.0 * eps * std::max({std::abs(t), std::abs(t_), std::abs(h)});
  if (std::abs(t - t_) > slack) return false;
  return y == y_;
}

}  // namespace odestudy::sundials
