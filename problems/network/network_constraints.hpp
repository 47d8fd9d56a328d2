// A spring network's position constraints (see problems/constraints.hpp): distance links (the
// cloth's structural springs, say), the pins, and the obstacle.
//
// One sweep, in the order of the notes' "Enforce Constraint" step:
//   link (i, j), d = x_j - x_i, L = |d|, target length l* (l0, or (1 + sigma) l0 when
//   stretched beyond it):
//     x_i += w_i / (w_i + w_j) (L - l*) / L d,   x_j -= w_j / (w_i + w_j) (L - l*) / L d
//   (for equal masses the notes' halves), w the inverse masses;
//   obstacle: a free particle inside is moved to the surface, x += depth n.
// The obstacle comes last so that a projection always leaves particles outside. Pins are
// restored once before the sweeps; nothing in a sweep moves a particle of inverse mass 0.
#pragma once

#include <vector>

#include "odestudy/problems/constraints.hpp"
#include "odestudy/problems/network/obstacle.hpp"

namespace odestudy {

struct DistanceLink {
  Eigen::Index i = 0;
  Eigen::Index j = 0;
  double rest_length = 1.0;
};

class NetworkConstraints final : public Constraints {
 public:
  NetworkConstraints() = default;
  // particle_inverse_mass: one entry per particle; rest_positions: 3 per particle (pins return
  // there); length_scale: the length that pin and obstacle violations are measured against.
  NetworkConstraints(std::vector<DistanceLink> links, Vec particle_inverse_mass,
                     std::vector<Eigen::Index> pinned, Vec rest_positions, Obstacle obstacle,
                     double length_scale);

  double project(VRef x, const ProjectionSettings& settings) const override;
  double violation(CRef x, const ProjectionSettings& settings) const override;

  const std::vector<DistanceLink>& links() const { return links_; }

 private:
  std::vector<DistanceLink> links_;
  Vec inverse_mass_;  // per particle
  std::vector<Eigen::Index> pinned_;
  Vec rest_;
  Obstacle obstacle_;
  double length_scale_ = 1.0;
};

}  // namespace odestudy
