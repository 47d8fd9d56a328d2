// What the SUNDIALS adapters (cvode.cpp, arkode.cpp) share: owning handles for the C objects,
// return flags turned into messages that name the call and the flag, the right-hand-side
// trampoline, and the test that decides whether a step continues the previous one.
//
// Internal to integrators/sundials: the public headers (cvode.hpp, arkode.hpp) do not include
// it, so SUNDIALS types stay out of the rest of the code.
#pragma once

#include <cstdio>  // arkode_butcher.h uses FILE without including it

#include <arkode/arkode_butcher.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nonlinearsolver.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>

#include "odestudy/problems/problem.hpp"

namespace odestudy::sundials {

// The module a return flag comes from; it decides the table the flag's name is looked up in.
enum class Module {
  cvode,     // CV_* flags of the CVODE integrator (CVodeGetReturnFlagName)
  cvode_ls,  // CVLS_* flags of CVODE's linear-solver interface (CVodeGetLinReturnFlagName)
  arkode,    // ARK_* flags (ERKStepGetReturnFlagName)
  other,     // SUNContext, SUNMatrix, SUNLinearSolver: no name table, the number is given
};

// The flag's symbolic name, e.g. "CV_TOO_MUCH_WORK".
[[nodiscard]] std::string flag_name(Module module, int flag);
// "CVode failed: CV_TOO_MUCH_WORK (-1)".
[[nodiscard]] std::string flag_message(Module module, std::string_view call, int flag);

// A SUNDIALS call failed at setup (misuse or out of memory); what() is flag_message().
class SundialsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Setup-time check of a return flag: throws SundialsError when flag < 0. The hot path
// (step) never throws; it turns the flag into a StepStatus and a message instead.
void check_flag(Module module, std::string_view call, int flag);

// Setup-time check of a constructor's result: throws SundialsError when it is null.
template <class Handle>
Handle check_created(Handle handle, std::string_view call) {
  if (handle == nullptr) throw SundialsError(std::string(call) + " failed: returned null");
  return handle;
}

// Owning handles: each C object is freed exactly once, by the matching SUNDIALS function.
struct ContextDeleter {
  void operator()(SUNContext context) const { SUNContext_Free(&context); }
};
struct VectorDeleter {
  void operator()(N_Vector v) const { N_VDestroy(v); }
};
struct MatrixDeleter {
  void operator()(SUNMatrix A) const { SUNMatDestroy(A); }
};
struct LinearSolverDeleter {
  void operator()(SUNLinearSolver ls) const { SUNLinSolFree(ls); }
};
struct NonlinearSolverDeleter {
  void operator()(SUNNonlinearSolver nls) const { SUNNonlinSolFree(nls); }
};
struct ButcherTableDeleter {
  void operator()(ARKodeButcherTable B) const { ARKodeButcherTable_Free(B); }
};
// Integrator memory (CVodeFree, ERKStepFree take the address of the pointer).
template <void (*Free)(void**)>
struct MemoryDeleter {
  void operator()(void* memory) const { Free(&memory); }
};

using Context = std::unique_ptr<std::remove_pointer_t<SUNContext>, ContextDeleter>;
using Vector = std::unique_ptr<std::remove_pointer_t<N_Vector>, VectorDeleter>;
using Matrix = std::unique_ptr<std::remove_pointer_t<SUNMatrix>, MatrixDeleter>;
using LinearSolver = std::unique_ptr<std::remove_pointer_t<SUNLinearSolver>, LinearSolverDeleter>;
using NonlinearSolver =
    std::unique_ptr<std::remove_pointer_t<SUNNonlinearSolver>, NonlinearSolverDeleter>;
using ButcherTable =
    std::unique_ptr<std::remove_pointer_t<ARKodeButcherTable>, ButcherTableDeleter>;
template <void (*Free)(void**)>
using SolverMemory = std::unique_ptr<void, MemoryDeleter<Free>>;

[[nodiscard]] Context make_context();
[[nodiscard]] Vector make_vector(Eigen::Index size, SUNContext context);

// The data of a serial N_Vector as an Eigen vector, without a copy.
inline Eigen::Map<Vec> view(N_Vector v) {
  return {N_VGetArrayPointer(v), static_cast<Eigen::Index>(N_VGetLength(v))};
}

// What the right-hand-side trampoline needs; passed to SUNDIALS as its user data and read
// back only inside the callbacks of this folder.
struct RhsBinding {
  const Problem* problem = nullptr;
  // Report a non-finite f(t, y) as a recoverable failure, so that an adaptive solver retries
  // with a smaller step instead of propagating NaN into its error estimate.
  bool flag_nonfinite = false;
};

// f(t, y) for CVODE and ARKODE (CVRhsFn and ARKRhsFn have this signature): calls
// problem->rhs on views of the vectors, so the evaluation is counted by the problem and
// nothing is copied or allocated.
int rhs_callback(double t, N_Vector y, N_Vector ydot, void* binding);

// Collects the messages SUNDIALS would print to stderr, so a failed step can report the
// solver's own explanation (e.g. "mxstep steps taken before reaching tout") in its message.
struct ErrorLog {
  std::string last_error;
  // CVErrHandlerFn / ARKErrHandlerFn; warnings (positive codes) are dropped.
  static void handler(int code, const char* module, const char* function, char* message, void* log);
};

// Decides whether step(t, h, y) continues the previous step: the same time (to rounding -
// the driver computes t_k = t0 + k h, which may differ from t_{k-1} + h in the last bits),
// the same direction, and bit for bit the state that step returned. Anything else is a new
// initial value problem and the solver is reinitialized at (t, y).
class Continuation {
 public:
  void resize(Eigen::Index n) {
    y_.resize(n);
    valid_ = false;
  }
  void invalidate() { valid_ = false; }
  void record(double t, double h, CRef y) {
    t_ = t;
    direction_ = h;
    y_ = y;
    valid_ = true;
  }
  [[nodiscard]] bool continues(double t, double h, CRef y) const;

 private:
  Vec y_;
  double t_ = 0.0;
  double direction_ = 0.0;
  bool valid_ = false;
};

}  // namespace odestudy::sundials
