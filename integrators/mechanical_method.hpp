// Shared plumbing of the methods that work on the x'' view M x'' = f(t, x, v): they refuse
// problems without one, split y into (x, v) in caches sized once, and can tell whether a
// step continues the previous one (so that a stored force or a previous position may be
// reused) or starts afresh.
#pragma once

#include "odestudy/integrators/integrator.hpp"

namespace odestudy {

class MechanicalMethod : public Integrator {
 public:
  std::optional<std::string> not_applicable(const Problem& p) const override {
    return requires_mechanical(p, info().name);
  }
  void init(const Problem& p, double /*t0*/, const Vec& y0) override {
    const Eigen::Index n = p.mechanical()->dofs();
    for (Vec* c : {&x_, &v_, &a_, &w1_, &w2_}) c->resize(n);
    last_y_.resize(y0.size());
    continuing_ = false;
  }

 protected:
  static const MechanicalSystem& system(const Problem& p) { return *p.mechanical(); }
  // True when y is exactly what the previous step returned (and, with h, the same h).
  bool continues(const Vec& y) const { return continuing_ && y == last_y_; }
  bool continues(const Vec& y, double h) const { return continues(y) && h == last_h_; }
  void remember(const Vec& y, double h) {
    last_y_ = y;
    last_h_ = h;
    continuing_ = true;
  }

  // How position Verlet makes its first step x_1 (it needs x_{k-1}, which x_0 lacks).
  enum class VerletStart {
    taylor,  // the notes' x_1 = x_0 + h v_0 + h^2/2 a_0: local error O(h^3), global order 2
    euler,   // a naive x_1 = x_0 + h v_0: its O(h^2) error is a velocity error of O(h), so
             // the global error is O(h): the method drops to order 1
  };

  // Position Verlet, shared by `verlet` and `verlet-constrained`. First the positions:
  //   a_k = M^{-1} f(t_k, x_k, v_k),  x_{k+1} = 2 x_k - x_{k-1} + h^2 a_k  into w1_,
  // with the start when the step does not continue the previous one (w2_ holds x_{k-1}).
  void verlet_positions(const MechanicalSystem& m, double t, double h, const Vec& y,
                        VerletStart start = VerletStart::taylor) {
    const bool restart = !continues(y, h);
    m.split(y, x_, v_);
    m.acceleration(t, x_, v_, a_);
    Vec& x_next = w1_;
    const Vec& x_prev = w2_;
    if (restart) {
      x_next = x_ + h * v_;
      if (start == VerletStart::taylor) x_next += (0.5 * h * h) * a_;
    } else {
      x_next = 2.0 * x_ - x_prev + (h * h) * a_;
    }
  }
  // Then the velocity readout v_{k+1} = (x_{k+1} - x_k)/h + h/2 a_k (O(h^2)) from the
  // (possibly projected) x_{k+1} in w1_; writes y and shifts x_k into x_{k-1}.
  void verlet_finish(const MechanicalSystem& m, double h, Vec& y) {
    v_ = (w1_ - x_) / h + (0.5 * h) * a_;
    w2_ = x_;
    m.join(w1_, v_, y);
    remember(y, h);
  }

  Vec x_, v_, a_;  // position, velocity, acceleration
  Vec w1_, w2_;    // method-specific work vectors

 private:
  Vec last_y_;
  double last_h_ = 0.0;
  bool continuing_ = false;
};

}  // namespace odestudy
