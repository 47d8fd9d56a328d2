// The square cloth grid: n x n particles, particle (i, j) at index p = i + n j and rest
// position (i s, j s, 0), and the springs between them (X. Provot, "Deformation constraints
// in a mass-spring model to describe rigid cloth behavior", 1995):
//   structural (i, j)-(i+1, j), (i, j)-(i, j+1)   resist stretch
//   shear      (i, j)-(i+1, j+1), (i+1, j)-(i, j+1)   resist shear
//   bend       (i, j)-(i+2, j), (i, j)-(i, j+2)   resist folding
#pragma once

#include <Eigen/Core>

#include <vector>

namespace odestudy {

enum class SpringType { structural, shear, bend };

struct GridLink {
  Eigen::Index i = 0;  // particle indices
  Eigen::Index j = 0;
  SpringType type = SpringType::structural;
};

enum class PinMode {
  none,
  corners,  // particles (0, n-1) and (n-1, n-1)
  edge,     // the row j = n-1
};

inline Eigen::Index grid_index(Eigen::Index n, Eigen::Index i, Eigen::Index j) {
  return i + n * j;
}

// The rest positions (i s, j s, 0), particle-major.
Eigen::VectorXd grid_positions(Eigen::Index n, double spacing);

// Every spring of the grid: structural ones first, then shear, then bend.
// Counts: 2 n (n-1) structural, 2 (n-1)^2 shear, 2 n (n-2) bend.
std::vector<GridLink> grid_links(Eigen::Index n);

// The pinned particles, in increasing index order.
std::vector<Eigen::Index> pinned_particles(Eigen::Index n, PinMode mode);

}  // namespace odestudy
