#include "odestudy/problems/damped_spring.hpp"

#include <fmt/format.h>

#include <cmath>
#include <vector>

namespace odestudy {

namespace {

Vec3 seg3(CRef v, int particle) {
  return v.segment<3>(3 * particle);
}

}  // namespace

DampedSpring::DampedSpring(const Parameters& p)
    : MechanicalProblem(p),
      m1_(p.real("m1")),
      m2_(p.real("m2")),
      stretch_(p.real("stretch")),
      spin_(p.real("spin")),
      anchored_(p.flag("anchored")),
      inverse_mass_(6) {
  spring_.ks = p.real("ks");
  spring_.kd = p.real("kd");
  spring_.l0 = p.real("l0");
  spring_.law = p.choice("law") == "strain" ? SpringLaw::strain : SpringLaw::absolute;
  if (!(stretch_ > -spring_.l0))
    throw InvalidParameter(fmt::format(
        "parameter stretch: invalid value {:g}; accepted: a real number > -l0 = {:g} (the masses "
        "must start apart)",
        stretch_, -spring_.l0));
  inverse_mass_ << Vec::Constant(3, anchored_ ? 0.0 : 1.0 / m1_), Vec::Constant(3, 1.0 / m2_);

  // The 1D exact solution stays valid while the spring cannot collapse: |e(t)| is bounded by
  // |e0| (1 + gamma / omega_d) for the under-damped case and by |e0| otherwise.
  const double mu = anchored_ ? m2_ : 1.0 / (1.0 / m1_ + 1.0 / m2_);
  const double gamma = spring_.kd / (2.0 * mu);
  const double omega0 = natural_frequency();
  const double bound =
      gamma < omega0
          ? std::abs(stretch_) * (1.0 + gamma / std::sqrt(omega0 * omega0 - gamma * gamma))
          : std::abs(stretch_);
  exact_valid_ = spin_ == 0.0 && bound < spring_.l0;
}

double DampedSpring::natural_frequency() const {
  const double mu = anchored_ ? m2_ : 1.0 / (1.0 / m1_ + 1.0 / m2_);
  return std::sqrt(spring_.k() / mu);
}

Vec DampedSpring::initial_state() const {
  Vec y = Vec::Zero(12);
  y[3] = spring_.l0 + stretch_;  // x2 = (l0 + stretch, 0, 0)
  y[10] = spin_;                 // v2 = (0, spin, 0)
  return y;
}

void DampedSpring::eval_force(double /*t*/, CRef x, CRef v, VRef f) const {
  const Vec3 f1 = spring_force(spring_, seg3(x, 0), seg3(x, 1), seg3(v, 0), seg3(v, 1));
  f.segment<3>(0) = f1;
  f.segment<3>(3) = -f1;
}

void DampedSpring::eval_force_jacobians(double /*t*/, CRef x, CRef v, SpMat* K, SpMat* D,
                                        Stiffness kind) const {
  const Vec3 x1 = seg3(x, 0), x2 = seg3(x, 1);
  // Each of K, D receives the notes' four blocks: B_ij = B, B_ji = B, B_ii = B_jj = -B.
  auto assemble = [](const Mat3& B, SpMat& M) {
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(36);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        t.emplace_back(a, b, -B(a, b));
        t.emplace_back(a, 3 + b, B(a, b));
        t.emplace_back(3 + a, b, B(b, a));  // K_ji = K_ij^T (= K_ij for the spring part)
        t.emplace_back(3 + a, 3 + b, -B(b, a));
      }
    M.resize(6, 6);
    M.setFromTriplets(t.begin(), t.end());
  };
  if (K != nullptr) {
    Mat3 B = spring_stiffness_block(spring_, x1, x2, kind == Stiffness::spring_definite);
    SpMat Ks;
    assemble(B, Ks);
    if (kind == Stiffness::exact) {
      // The damper's position term is not symmetric: df_1/dx_2 = C, df_1/dx_1 = -C,
      // df_2/dx_2 = -df_1/dx_2 = -C, df_2/dx_1 = C.
      const Mat3 C = damper_position_block(spring_, x1, x2, seg3(v, 0), seg3(v, 1));
      std::vector<Eigen::Triplet<double>> t;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
          t.emplace_back(a, b, -C(a, b));
          t.emplace_back(a, 3 + b, C(a, b));
          t.emplace_back(3 + a, b, C(a, b));
          t.emplace_back(3 + a, 3 + b, -C(a, b));
        }
      SpMat Kd(6, 6);
      Kd.setFromTriplets(t.begin(), t.end());
      Ks += Kd;
    }
    *K = Ks;
  }
  if (D != nullptr) assemble(damper_velocity_block(spring_, x1, x2), *D);
}

std::pair<double, double> DampedSpring::stretch_at(double t) const {
  const double mu = anchored_ ? m2_ : 1.0 / (1.0 / m1_ + 1.0 / m2_);
  const double gamma = spring_.kd / (2.0 * mu);
  const double w0 = natural_frequency();
  const double e0 = stretch_;  // e(0) = e0, e'(0) = 0
  const double disc = gamma * gamma - w0 * w0;
  const double decay = std::exp(-gamma * t);
  if (disc < 0.0) {
    // under-damped: e = exp(-gamma t) (A cos wd t + B sin wd t), A = e0, B = gamma e0 / wd
    const double wd = std::sqrt(-disc);
    const double a = e0, b = gamma * e0 / wd;
    const double c = std::cos(wd * t), s = std::sin(wd * t);
    const double e = decay * (a * c + b * s);
    return {e, -gamma * e + decay * wd * (b * c - a * s)};
  }
  if (disc == 0.0) {  // critical: e = exp(-gamma t) e0 (1 + gamma t)
    return {decay * e0 * (1.0 + gamma * t), -decay * e0 * gamma * gamma * t};
  }
  // over-damped: e = c1 exp(r1 t) + c2 exp(r2 t), c1 + c2 = e0, r1 c1 + r2 c2 = 0
  const double sq = std::sqrt(disc);
  const double r1 = -gamma + sq, r2 = -gamma - sq;
  const double c1 = -r2 * e0 / (r1 - r2), c2 = e0 - c1;
  const double g1 = c1 * std::exp(r1 * t), g2 = c2 * std::exp(r2 * t);
  return {g1 + g2, r1 * g1 + r2 * g2};
}

std::optional<Vec> DampedSpring::exact(double t) const {
  if (!exact_valid_) return std::nullopt;
  // The centre of mass weighted by the masses (inverse masses w_i cover the anchored case)
  // stays put; a change of separation moves mass i by the share w_i / (w1 + w2).
  const double w1 = inverse_mass_[0], w2 = inverse_mass_[3];
  const double share1 = w1 / (w1 + w2), share2 = w2 / (w1 + w2);
  const auto [e, de] = stretch_at(t);
  Vec y = Vec::Zero(12);
  y[0] = -share1 * (e - stretch_);
  y[3] = spring_.l0 + stretch_ + share2 * (e - stretch_);
  y[6] = -share1 * de;
  y[9] = share2 * de;
  return y;
}

std::optional<double> DampedSpring::energy(CRef y) const {
  const double kinetic =
      0.5 * (m1_ * y.segment<3>(6).squaredNorm() + m2_ * y.segment<3>(9).squaredNorm());
  return kinetic + spring_potential(spring_, y.segment<3>(0), y.segment<3>(3));
}

std::optional<Vec> DampedSpring::momentum(CRef y) const {
  return Vec(m1_ * y.segment<3>(6) + m2_ * y.segment<3>(9));
}

const ProblemEntry& damped_spring_entry() {
  static const ProblemEntry entry{
      "damped-spring",
      "two masses, one spring with damper (3D); exact 1D damped oscillator when spin = 0",
      {ParameterSpec::positive("m1", 1.0, "mass 1 [kg]"),
       ParameterSpec::positive("m2", 1.0, "mass 2 [kg]"),
       ParameterSpec::positive("ks", 10.0, "spring stiffness [N/m]"),
       ParameterSpec::non_negative("kd", 0.5, "damper coefficient [N s/m]"),
       ParameterSpec::positive("l0", 1.0, "rest length [m]"),
       ParameterSpec::real("stretch", 0.5, -1e300, 1e300, false,
                           "initial stretch along x [m] (> -l0)"),
       ParameterSpec::real("spin", 0.5, -1e300, 1e300, false,
                           "initial velocity of mass 2 along y [m/s]"),
       ParameterSpec::choice("law", {"absolute", "strain"}, 0,
                             "force law: ks (L - l0) or ks (L - l0) / l0"),
       ParameterSpec::flag("anchored", false, "mass 1 fixed in space")},
      true,
      false,
      true,
      [](const Parameters& p) { return std::make_unique<DampedSpring>(p); }};
  return entry;
}

}  // namespace odestudy
