#include "odestudy/problems/network/network_constraints.hpp"

#include <algorithm>
#include <cmath>

namespace odestudy {

namespace {

// The length a link is projected to, given its current length L.
double target_length(const DistanceLink& link, double L, const ProjectionSettings& settings) {
  if (settings.links == LinkMode::rigid) return link.rest_length;
  return std::min(L, (1.0 + settings.max_stretch) * link.rest_length);
}

}  // namespace

NetworkConstraints::NetworkConstraints(std::vector<DistanceLink> links, Vec particle_inverse_mass,
                                       std::vector<Eigen::Index> pinned, Vec rest_positions,
                                       Obstacle obstacle, double length_scale)
    : links_(std::move(links)),
      inverse_mass_(std::move(particle_inverse_mass)),
      pinned_(std::move(pinned)),
      rest_(std::move(rest_positions)),
      obstacle_(obstacle),
      length_scale_(length_scale) {}

double NetworkConstraints::project(VRef x, const ProjectionSettings& settings) const {
  for (Eigen::Index p : pinned_) x.segment<3>(3 * p) = rest_.segment<3>(3 * p);
  for (int sweep = 0; sweep < settings.iterations; ++sweep) {
    for (const DistanceLink& link : links_) {
      const double wi = inverse_mass_[link.i];
      const double wj = inverse_mass_[link.j];
      if (wi + wj == 0.0) continue;
      const Vec3 d = x.segment<3>(3 * link.j) - x.segment<3>(3 * link.i);
      const double L = d.norm();
      const double target = target_length(link, L, settings);
      if (L == target || L == 0.0) continue;
      // x_i += w_i/(w_i+w_j) (L - l*)/L d,  x_j -= w_j/(w_i+w_j) (L - l*)/L d
      const Vec3 correction = (L - target) / (L * (wi + wj)) * d;
      x.segment<3>(3 * link.i) += wi * correction;
      x.segment<3>(3 * link.j) -= wj * correction;
    }
    if (!obstacle_.active()) continue;
    Penetration pen;
    for (Eigen::Index p = 0; p < inverse_mass_.size(); ++p) {
      if (inverse_mass_[p] == 0.0) continue;
      if (obstacle_.penetrates(x.segment<3>(3 * p), pen))
        x.segment<3>(3 * p) += pen.depth * pen.normal;
    }
  }
  return violation(x, settings);
}

double NetworkConstraints::violation(CRef x, const ProjectionSettings& settings) const {
  double worst = 0.0;
  for (const DistanceLink& link : links_) {
    const double L = (x.segment<3>(3 * link.j) - x.segment<3>(3 * link.i)).norm();
    worst = std::max(worst, std::abs(L - target_length(link, L, settings)) / link.rest_length);
  }
  for (Eigen::Index p : pinned_)
    worst = std::max(worst, (x.segment<3>(3 * p) - rest_.segment<3>(3 * p)).norm() / length_scale_);
  if (obstacle_.active()) {
    Penetration pen;
    for (Eigen::Index p = 0; p < inverse_mass_.size(); ++p)
      if (inverse_mass_[p] != 0.0 && obstacle_.penetrates(x.segment<3>(3 * p), pen))
        worst = std::max(worst, pen.depth / length_scale_);
  }
  return worst;
}

}  // namespace odestudy
