// The cloth: an n x n grid of point masses joined by structural, shear and bend springs with
// dampers (lecture "Feder-Masse-Systeme"; X. Provot, "Deformation constraints in a mass-spring
// model to describe rigid cloth behavior", Graphics Interface 1995), a builder of the spring
// network (problems/network/spring_network.hpp: the equation of motion, its invariants, K and
// D, the kernels):
//
//   M x'' = f(x, v) = sum over springs of the notes' spring-damper force (problems/spring.hpp)
//                     + m g (0, 0, -1) per particle                         gravity
//                     - anchor_ks (x_p - x_p^rest) per particle              anchors
//                     + k_contact d n for particles inside the obstacle      contact (f_coll)
//
// Particle (i, j) has index p = i + n j and starts at rest at (i s, j s, 0), s = size/(n-1);
// every spring's rest length is its initial length divided by 1 + prestretch, so the cloth
// starts unstressed by default (prestretch = 0) and released under tension (> 0) or
// compression (< 0) otherwise. The total mass is spread evenly, m = mass / n^2. The springs
// are listed in grid order (problems/cloth/grid.hpp), in the groups structural, shear and bend;
// the constraint projection's distance links are the structural springs, its length scale the
// spacing s. A plane obstacle's penetration limit is a tenth of the cloth's size.
//
// Thin over the network: Cloth adds only the grid's own facts (n, spacing, particle mass),
// which tests and benchmarks read; everything else is the network's.
//
// Defaults (n = 10, size 1 m, mass 1 kg, so m = 0.01 kg and s = 1/9 m; ks_structural = 1e4,
// ks_shear = 1e3, ks_bend = 1e2 N/m, kd = 1 N s/m, absolute law, g = 9.81 m/s^2, corners
// pinned, no anchors, no obstacle; t_end = 2 s). At rest the stiffest mode of M^-1 K has
// omega_max = 2.07e3 rad/s, so symplectic Euler / leapfrog / Verlet need h < 2 / omega_max =
// 9.7e-4 s (undamped; 8.0e-4 s with the default dampers, from the spectral radius of the step
// matrix). Explicit Euler needs h < 1.07e-4 s to keep the damped stiff modes inside its
// stability disc (|1 + h lambda| <= 1 over the spectrum of the first-order Jacobian) and is
// never strictly stable on the undamped transverse modes, which grow slowly, like
// exp(omega^2 h t / 2). Both limits lie in the notes' range 1e-4 .. 1e-3 s; test_cloth.cpp
// pins omega_max and the explicit Euler limit. The largest damping rate, the top eigenvalue
// of -M^-1 D, is 959 /s.
#pragma once

#include <vector>

#include "odestudy/problems/cloth/grid.hpp"
#include "odestudy/problems/network/spring_network.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {

class Cloth final : public SpringNetwork {
 public:
  // Throws InvalidParameter when the obstacle starts inside or against the cloth.
  explicit Cloth(const Parameters& p);

  Eigen::Index n() const { return n_; }
  double spacing() const { return spacing_; }
  double particle_mass() const { return particle_mass_; }

 private:
  Eigen::Index n_ = 0;
  double spacing_ = 0.0;
  double particle_mass_ = 0.0;
};

// The network the parameters describe (a spring's group is its SpringType); throws
// InvalidParameter when the obstacle starts inside or against the cloth.
NetworkDescription cloth_description(const Parameters& p);

// The cloth's parameters, as the registry and the command line see them.
std::vector<ParameterSpec> cloth_parameters();
const ProblemEntry& cloth_entry();

}  // namespace odestudy
