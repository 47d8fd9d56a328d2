// Position constraints for projection methods (lecture "Feder-Masse-Systeme", "Constraints"):
// after an unconstrained Verlet step the positions are moved back onto the constraints.
//
// The constraints of a mass-spring system are
//   - distance links |x_j - x_i| = l0 (rigid) or |x_j - x_i| <= (1 + sigma) l0 (maximum
//     stretch, Provot 1995), enforced as in the notes by moving both ends along r_ij,
//   - pins (fixed particles return to their rest positions),
//   - obstacles (a particle inside is pushed out to the surface).
// Several constraints share a particle, so one pass does not satisfy them all; they are
// relaxed by a few Gauss-Seidel sweeps (Jakobsen, "Advanced Character Physics", GDC 2001),
// each link's correction split by inverse mass so that pinned particles (inverse mass 0) do
// not move.
#pragma once

#include "odestudy/problems/problem.hpp"

namespace odestudy {

enum class LinkMode {
  rigid,        // |x_j - x_i| = l0
  max_stretch,  // |x_j - x_i| <= (1 + max_stretch) l0; shorter links are left alone
};

// How a projection method asks for its constraints to be enforced.
struct ProjectionSettings {
  int iterations = 4;  // Gauss-Seidel sweeps over all constraints
  LinkMode links = LinkMode::max_stretch;
  double max_stretch = 0.1;  // allowed relative elongation in LinkMode::max_stretch
};

class Constraints {
 public:
  virtual ~Constraints() = default;

  // Moves the positions x (particle-major, the x half of y) towards the constraints by
  // settings.iterations sweeps and returns violation(x, settings) afterwards. Allocates
  // nothing.
  virtual double project(VRef x, const ProjectionSettings& settings) const = 0;

  // The largest relative violation at x: for a link |L - l*| / l0 where it is violated (l* the
  // rest length, or the maximum length of a stretched link), for a pin or an obstacle the
  // distance to where the particle belongs divided by the system's length scale.
  virtual double violation(CRef x, const ProjectionSettings& settings) const = 0;
};

}  // namespace odestudy
