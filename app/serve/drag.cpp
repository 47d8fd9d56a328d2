#include "app/serve/drag.hpp"

#include <fmt/format.h>

#include <stdexcept>

namespace odestudy::serve {

std::optional<std::string> not_particles(const Problem& p) {
  const MechanicalSystem* m = p.mechanical();
  if (m == nullptr)
    return fmt::format("{} is a first-order equation with no x'' view, not particles", p.name());
  if (m->dofs() % 3 != 0)
    return fmt::format("{} has {} degrees of freedom, not particles in 3D", p.name(), m->dofs());
  if (&m->owner() != &p || p.initial_state().size() != 2 * m->dofs())
    return fmt::format("{} does not keep its state as [x; v]", p.name());
  return std::nullopt;
}

namespace {

const MechanicalSystem& checked_view(const Problem& p) {
  if (auto why = not_particles(p)) throw std::invalid_argument(*why);
  return *p.mechanical();
}

}  // namespace

DragProblem::DragProblem(std::unique_ptr<Problem> inner)
    : MechanicalProblem(inner->parameters()), inner_(std::move(inner)), m_(checked_view(*inner_)) {}

double DragProblem::drag_stiffness(Eigen::Index particle, double omega) const {
  const double w = m_.inverse_mass()[3 * particle];
  return w > 0.0 ? (omega / 8.0) * (omega / 8.0) / w : 0.0;
}

std::optional<double> DragProblem::energy(CRef y) const {
  auto e = inner_->energy(y);
  if (e && drag_) {
    // k |x_p - X|^2 / 2
    const Vec3 d = y.segment<3>(3 * drag_->particle) - drag_->target;
    *e += 0.5 * drag_->stiffness * d.squaredNorm();
  }
  return e;
}

void DragProblem::eval_force(double t, CRef x, CRef v, VRef f) const {
  m_.force(t, x, v, f);
  if (drag_)
    f.segment<3>(3 * drag_->particle) -=
        drag_->stiffness * (x.segment<3>(3 * drag_->particle) - drag_->target);
}

void DragProblem::eval_force_jacobians(double t, CRef x, CRef v, SpMat* K, SpMat* D,
                                       Stiffness kind) const {
  m_.force_jacobians(t, x, v, K, D, kind);
  if (drag_ && K != nullptr) {
    // -k I_3 on the particle's diagonal block; a particle system's pattern holds that block, so
    // coeffRef finds the entries without inserting.
    for (Eigen::Index a = 3 * drag_->particle; a < 3 * drag_->particle + 3; ++a)
      K->coeffRef(a, a) -= drag_->stiffness;
  }
}

void DragProblem::apply_stiffness(double t, CRef x, CRef v, Stiffness kind, CRef p,
                                  VRef out) const {
  m_.apply_stiffness(t, x, v, kind, p, out);
  if (drag_)
    out.segment<3>(3 * drag_->particle) -= drag_->stiffness * p.segment<3>(3 * drag_->particle);
}

}  // namespace odestudy::serve
