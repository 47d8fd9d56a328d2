// Newton's method for the stage equation of the one-stage implicit methods,
//
//   G(z) = z - y - h f(t + theta h, y + theta (z - y)) = 0,   z = y_{k+1}
//
// theta = 1 gives implicit Euler, theta = 1/2 the implicit midpoint rule. Each iteration
// solves (I - theta h J(u)) dz = -G(z) with J = df/dy at the current stage value u (full
// Newton: quadratic convergence), J analytic where the problem has one and forward
// differences otherwise, and an LU factorization: dense (partial pivoting) up to 64 unknowns,
// else sparse (Eigen::SparseLU) with its symbolic analysis done once per sparsity pattern.
// Converged when |dz|_inf <= tol (1 + |z|_inf).
#pragma once

#include <Eigen/LU>
#include <Eigen/SparseLU>

#include "odestudy/integrators/integrator.hpp"

namespace odestudy {

class StageNewton {
 public:
  static std::vector<ParameterSpec> options();
  explicit StageNewton(const Parameters& options);

  void init(const Problem& p, Eigen::Index n);
  [[nodiscard]] StepStatus solve(const Problem& p, double t, double h, double theta, const Vec& y,
                                 Vec& z, StepStats& stats);

 private:
  void jacobian(const Problem& p, double t, const Vec& u);  // J_ = df/dy(t, u)

  double tol_;
  long max_iterations_;
  bool finite_differences_;
  SpMat J_, A_, identity_;
  Eigen::SparseLU<SpMat> lu_;
  static constexpr Eigen::Index kDenseLimit = 64;  // dense LU up to this many unknowns
  bool dense_ = false;
  Eigen::MatrixXd dense_A_;
  Eigen::PartialPivLU<Eigen::MatrixXd> dense_lu_;
  bool analyzed_ = false;
  Eigen::Index pattern_nnz_ = -1;
  Vec u_, fu_, g_, dz_, fd_u_, fd_f_;
  Eigen::MatrixXd fd_dense_;
};

// A one-stage implicit method y_{k+1} = z with G(z) = 0 for a fixed theta.
class ThetaMethod final : public Integrator {
 public:
  ThetaMethod(const MethodInfo& info, double theta, const Parameters& options)
      : info_(info), theta_(theta), newton_(options) {}
  const MethodInfo& info() const override { return info_; }
  void init(const Problem& p, double t0, const Vec& y0) override;
  StepStatus step(const Problem& p, double t, double h, Vec& y, StepStats& stats) override;

 private:
  const MethodInfo& info_;
  double theta_;
  StageNewton newton_;
  Vec z_;
};

}  // namespace odestudy
