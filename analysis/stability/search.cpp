// The search helpers of the stability studies (analysis/stability.hpp): the onset of a
// property on a geometric grid with bisection, the shortest linear recurrence of a sequence of
// states and its roots, and what a mode's one-step eigenvalue means physically.
#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include <algorithm>
#include <cmath>

#include "odestudy/analysis/stability/support.hpp"

namespace odestudy {

using stability::kPi;

std::optional<double> first_onset(const std::function<bool(double)>& happens,
                                  const OnsetSearch& search) {
  double lo = 0.0;
  for (double s = search.start; s <= search.bound; s *= search.growth) {
    if (!happens(s)) {
      lo = s;
      continue;
    }
    double hi = s;
    while (hi - lo > search.tolerance * hi) {
      const double mid = 0.5 * (lo + hi);
      (happens(mid) ? hi : lo) = mid;
    }
    return 0.5 * (lo + hi);
  }
  return std::nullopt;
}

double Recurrence::spectral_radius() const {
  double r = 0.0;
  for (const Complex& z : roots) r = std::max(r, std::abs(z));
  return r;
}

Complex Recurrence::dominant() const {
  Complex best = 0.0;
  for (const Complex& z : roots) {
    const double gap = std::abs(z) - std::abs(best);
    if (gap > 1e-12 * std::abs(best) || (gap >= -1e-12 * std::abs(best) && z.imag() > best.imag()))
      best = z;
  }
  return best;
}

bool Recurrence::stable(double margin) const {
  if (degree == 1) return std::abs(coefficients[0]) <= 1.0 + margin;
  if (degree == 2) {
    // lambda^2 + a1 lambda + a0 with a1 = -c1, a0 = -c2 has both roots in the closed unit disc
    // iff |a0| <= 1 and |a1| <= 1 + a0 (Jury).
    const double c1 = coefficients[0], c2 = coefficients[1];
    return std::abs(c2) <= 1.0 + margin && std::abs(c1) <= 1.0 - c2 + margin;
  }
  // Roots of higher degree carry errors of order sqrt(margin) near a multiple root.
  return spectral_radius() <= 1.0 + std::sqrt(margin);
}

std::optional<Recurrence> fit_recurrence(const std::vector<Vec>& states, int max_degree,
                                         double tolerance) {
  if (states.empty()) return std::nullopt;
  for (const Vec& s : states)
    if (!s.allFinite()) return std::nullopt;
  const Eigen::Index m = states.front().size();
  const auto count = static_cast<Eigen::Index>(states.size());
  for (int d = 1; d <= max_degree; ++d) {
    const Eigen::Index equations = (count - d) * m;
    if (equations < d + 2) break;
    // Row k, component i: y_{k+d,i} = sum_j c_j y_{k+d-j,i}, scaled by the size of the states
    // it involves, so that a growing or decaying sequence weighs every step alike.
    Eigen::MatrixXd A(equations, d);
    Vec b(equations);
    Eigen::Index row = 0;
    for (Eigen::Index k = 0; k + d < count; ++k) {
      double scale = 0.0;
      for (int j = 0; j <= d; ++j)
        scale = std::max(scale, states[static_cast<std::size_t>(k + j)].lpNorm<Eigen::Infinity>());
      if (scale == 0.0) scale = 1.0;
      for (Eigen::Index i = 0; i < m; ++i, ++row) {
        for (int j = 1; j <= d; ++j)
          A(row, j - 1) = states[static_cast<std::size_t>(k + d - j)][i] / scale;
        b[row] = states[static_cast<std::size_t>(k + d)][i] / scale;
      }
    }
    const Vec c = A.colPivHouseholderQr().solve(b);
    const double norm = b.norm();
    const double residual = norm > 0.0 ? (A * c - b).norm() / norm : 0.0;
    if (!(residual <= tolerance)) continue;
    Recurrence r;
    r.degree = d;
    r.coefficients = c;
    r.residual = residual;
    // Roots of lambda^d - c_1 lambda^{d-1} - ... - c_d: eigenvalues of the companion matrix.
    Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(d, d);
    companion.row(0) = c.transpose();
    for (int j = 1; j < d; ++j) companion(j, j - 1) = 1.0;
    const Eigen::EigenSolver<Eigen::MatrixXd> solver(companion, false);
    for (Eigen::Index j = 0; j < d; ++j) r.roots.push_back(solver.eigenvalues()[j]);
    return r;
  }
  return std::nullopt;
}

ModeResponse mode_response(Complex lambda, double omega_h) {
  ModeResponse r;
  r.spectral_radius = std::abs(lambda);
  const double decay = std::log(r.spectral_radius);  // ln |lambda| per step
  const double phase = std::abs(std::arg(lambda));   // radians per step
  r.frequency_ratio = phase / omega_h;
  r.amplitude_ratio = std::exp(decay * 2.0 * kPi / omega_h);
  const double magnitude = std::hypot(decay, phase);                  // |ln lambda|
  r.damping_ratio = magnitude > 0.0 ? 0.0 - decay / magnitude : 0.0;  // 0 - x: no -0
  return r;
}

}  // namespace odestudy
