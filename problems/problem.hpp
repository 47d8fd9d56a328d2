// The problem interfaces: a first-order system y' = f(t, y), and its optional mechanical view
// M x'' = f(t, x, v) on which the second-order (Verlet-type) integrators work.
//
// Every evaluation of the right-hand side or of the force goes through the non-virtual
// rhs()/force() below, which count it. The counters are therefore measured, not declared by
// the integrators, and a test can audit "RK4 costs four evaluations a step".
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "odestudy/problems/parameters.hpp"

namespace odestudy {

using Vec = Eigen::VectorXd;
using SpMat = Eigen::SparseMatrix<double>;
// Views that bind to a whole vector or to a contiguous segment of one (the x or v half of y)
// without a copy. Outputs must already have the right size.
using CRef = Eigen::Ref<const Vec>;
using VRef = Eigen::Ref<Vec>;

// Writes the small dense matrix A into J with a full pattern. The first call (or a change of
// size) builds the pattern; later calls only overwrite the values, so J's storage stays the
// same (clearing a SparseMatrix and inserting again grows its buffer on every call, which
// made long implicit runs cost quadratic time).
inline void assign_dense(SpMat& J, const Eigen::Ref<const Eigen::MatrixXd>& A) {
  const bool same_pattern =
      J.rows() == A.rows() && J.cols() == A.cols() && J.isCompressed() && J.nonZeros() == A.size();
  if (!same_pattern) {
    J.resize(A.rows(), A.cols());
    J.reserve(Eigen::VectorXi::Constant(A.cols(), static_cast<int>(A.rows())));
    for (Eigen::Index j = 0; j < A.cols(); ++j)
      for (Eigen::Index i = 0; i < A.rows(); ++i) J.insert(i, j) = 0.0;
    J.makeCompressed();
  }
  // A compressed full pattern stores its values in column-major order, as A does.
  Eigen::Map<Eigen::MatrixXd>(J.valuePtr(), A.rows(), A.cols()) = A;
}

// Evaluations a problem has performed since the last reset().
struct EvalCounters {
  long rhs = 0;       // right-hand-side or force evaluations (one force = one rhs)
  long jacobian = 0;  // Jacobian / stiffness assemblies
};

// A named count of a problem's own work (contact detection on soft bodies: candidate pairs,
// tests, seconds), summed over its evaluations since construction; a run reports the change.
struct WorkCounter {
  std::string name;
  double value = 0.0;
};

class MechanicalSystem;
class Constraints;

// Which tangent stiffness K = df/dx a caller wants.
enum class Stiffness {
  exact,            // the full derivative of the force, damper position terms included
  spring,           // the notes' K: spring forces only (symmetric)
  spring_definite,  // the notes' K with compressed springs' transverse term dropped (-K psd)
};

class Problem {
 public:
  virtual ~Problem() = default;

  virtual std::string_view name() const = 0;
  const Parameters& parameters() const { return parameters_; }

  virtual Vec initial_state() const = 0;
  virtual double default_t_end() const = 0;

  // y' = f(t, y); counted.
  void rhs(double t, CRef y, VRef dydt) const {
    ++counters_.rhs;
    eval_rhs(t, y, dydt);
  }
  // The analytic Jacobian J = df/dy, if the problem has one; counted. Returns false if not.
  bool jacobian(double t, CRef y, SpMat& J) const {
    if (!has_jacobian()) return false;
    ++counters_.jacobian;
    eval_jacobian(t, y, J);
    return true;
  }
  virtual bool has_jacobian() const { return false; }

  virtual std::optional<Vec> exact(double /*t*/) const { return std::nullopt; }
  virtual std::optional<double> energy(CRef /*y*/) const { return std::nullopt; }
  virtual std::optional<Vec> momentum(CRef /*y*/) const { return std::nullopt; }
  // The deepest penetration of any particle into an obstacle (0 when none is inside), for
  // problems with obstacles.
  virtual std::optional<double> penetration(CRef /*y*/) const { return std::nullopt; }
  // The depth beyond which a penetration means the contact was not resolved (the penalty
  // force did not stop the particle in time), and what that depth is, in words.
  struct PenetrationLimit {
    double depth = 0.0;
    std::string basis;  // e.g. "a tenth of the sphere radius 0.3 m"
  };
  virtual std::optional<PenetrationLimit> penetration_limit() const { return std::nullopt; }
  // The x'' view, when the problem has one (nullptr otherwise).
  virtual const MechanicalSystem* mechanical() const { return nullptr; }

  const EvalCounters& counters() const { return counters_; }
  void reset_counters() const { counters_ = {}; }
  // The problem's own work counters (none for most problems), always in the same order.
  virtual std::vector<WorkCounter> work_counters() const { return {}; }

 protected:
  explicit Problem(Parameters p) : parameters_(std::move(p)) {}
  virtual void eval_rhs(double t, CRef y, VRef dydt) const = 0;
  virtual void eval_jacobian(double /*t*/, CRef /*y*/, SpMat& /*J*/) const {}
  // Lets a mechanical view count its force evaluations in the same place.
  void count_rhs() const { ++counters_.rhs; }
  void count_jacobian() const { ++counters_.jacobian; }
  friend class MechanicalSystem;

 private:
  Parameters parameters_;
  mutable EvalCounters counters_;
};

// M x'' = f(t, x, v), with a diagonal mass matrix given as one inverse mass per degree of
// freedom. Fixed (pinned) degrees of freedom have inverse mass 0: they are exactly removed
// from the dynamics, not approximated by a huge mass. The state of the first-order view is
// y = [x; v] unless split()/join() say otherwise (the rotating field maps y to (x, v)).
class MechanicalSystem {
 public:
  virtual ~MechanicalSystem() = default;

  virtual Eigen::Index dofs() const = 0;
  virtual const Vec& inverse_mass() const = 0;  // per DOF; 0 on fixed DOFs
  virtual bool velocity_dependent() const = 0;  // does f depend on v (damping)?

  // f(t, x, v); counted as one right-hand-side evaluation of owner().
  void force(double t, CRef x, CRef v, VRef f) const {
    owner().count_rhs();
    eval_force(t, x, v, f);
  }
  // a = M^{-1} f(t, x, v), zero on fixed DOFs; one counted force evaluation.
  void acceleration(double t, CRef x, CRef v, VRef a) const {
    force(t, x, v, a);
    a.array() *= inverse_mass().array();
  }
  // K = df/dx of the requested kind and D = df/dv (either pointer may be null); counted.
  // False if not available. A K or D that already holds this system's sparsity pattern is
  // refilled in place (no allocation); otherwise it is built.
  bool force_jacobians(double t, CRef x, CRef v, SpMat* K, SpMat* D,
                       Stiffness kind = Stiffness::exact) const {
    if (!has_force_jacobians()) return false;
    owner().count_jacobian();
    eval_force_jacobians(t, x, v, K, D, kind);
    return true;
  }
  virtual bool has_force_jacobians() const { return false; }

  // out = K p without assembling K (matrix-free). The default assembles; large systems
  // override it. Not counted as a Jacobian evaluation.
  virtual void apply_stiffness(double t, CRef x, CRef v, Stiffness kind, CRef p, VRef out) const;

  // The potential U(x) of the conservative forces, when the force has the form
  //   f(t, x, v) = -grad U(x) + D(x) v,   D = df/dv symmetric (negative semi-definite),
  // independent of v and t, and K of kind `spring` is -Hess U: what the stage Newton's
  // incremental potential needs (integrators/stage_newton.hpp). nullopt when the force has
  // no such form. Not counted as a force evaluation.
  virtual std::optional<double> potential(CRef /*x*/) const { return std::nullopt; }

  // Position constraints (distance links, pins, obstacles) for projection methods, or null.
  virtual const Constraints* constraints() const { return nullptr; }

  // y <-> (x, v). The default is y = [x; v].
  virtual void split(CRef y, VRef x, VRef v) const {
    x = y.head(dofs());
    v = y.tail(dofs());
  }
  virtual void join(CRef x, CRef v, VRef y) const {
    y.head(dofs()) = x;
    y.tail(dofs()) = v;
  }

  virtual const Problem& owner() const = 0;

 protected:
  virtual void eval_force(double t, CRef x, CRef v, VRef f) const = 0;
  virtual void eval_force_jacobians(double /*t*/, CRef /*x*/, CRef /*v*/, SpMat* /*K*/,
                                    SpMat* /*D*/, Stiffness /*kind*/) const {}
};

// A problem that is a mechanical system through and through: y = [x; v] and
// f(t, y) = [v; M^{-1} f(t, x, v)]. Its first-order Jacobian is assembled from K and D.
class MechanicalProblem : public Problem, public MechanicalSystem {
 public:
  const MechanicalSystem* mechanical() const override { return this; }
  const Problem& owner() const override { return *this; }
  bool has_jacobian() const override { return has_force_jacobians(); }

 protected:
  using Problem::Problem;
  void eval_rhs(double t, CRef y, VRef dydt) const override;
  void eval_jacobian(double t, CRef y, SpMat& J) const override;
};

}  // namespace odestudy
