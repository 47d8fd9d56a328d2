// Shared plumbing of the methods that work on the x'' view M x'' = f(t, x, v): they refuse
// problems without one, split y into (x, v) in caches sized once, and can tell whether a
// step continues the previous one (so that a stored force or a previous position may be
// reused) or starts afresh.
#pragma once

#include "integrators/integrator.hpp"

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

  Vec x_, v_, a_;  // position, velocity, acceleration
  Vec w1_, w2_;    // method-specific work vectors

 private:
  Vec last_y_;
  double last_h_ = 0.0;
  bool continuing_ = false;
};

}  // namespace odestudy
