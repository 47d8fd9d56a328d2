#include "odestudy/problems/cloth/grid.hpp"

#include <algorithm>

namespace odestudy {

Eigen::VectorXd grid_positions(Eigen::Index n, double spacing) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(3 * n * n);
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Index p = grid_index(n, i, j);
      x[3 * p] = static_cast<double>(i) * spacing;
      x[3 * p + 1] = static_cast<double>(j) * spacing;
    }
  }
  return x;
}

std::vector<GridLink> grid_links(Eigen::Index n) {
  std::vector<GridLink> links;
  links.reserve(static_cast<std::size_t>(2 * n * (n - 1) + 2 * (n - 1) * (n - 1) +
                                         2 * n * std::max<Eigen::Index>(n - 2, 0)));
  auto add = [&](Eigen::Index i0, Eigen::Index j0, Eigen::Index i1, Eigen::Index j1,
                 SpringType type) {
    if (i0 < 0 || j0 < 0 || i1 < 0 || j1 < 0 || i0 >= n || j0 >= n || i1 >= n || j1 >= n) return;
    links.push_back({grid_index(n, i0, j0), grid_index(n, i1, j1), type});
  };
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i < n; ++i) {
      add(i, j, i + 1, j, SpringType::structural);
      add(i, j, i, j + 1, SpringType::structural);
    }
  }
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i < n; ++i) {
      add(i, j, i + 1, j + 1, SpringType::shear);
      add(i + 1, j, i, j + 1, SpringType::shear);
    }
  }
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i < n; ++i) {
      add(i, j, i + 2, j, SpringType::bend);
      add(i, j, i, j + 2, SpringType::bend);
    }
  }
  return links;
}

std::vector<Eigen::Index> pinned_particles(Eigen::Index n, PinMode mode) {
  std::vector<Eigen::Index> pinned;
  switch (mode) {
    case PinMode::none:
      break;
    case PinMode::corners:
      pinned = {grid_index(n, 0, n - 1), grid_index(n, n - 1, n - 1)};
      break;
    case PinMode::edge:
      for (Eigen::Index i = 0; i < n; ++i) pinned.push_back(grid_index(n, i, n - 1));
      break;
  }
  return pinned;
}

}  // namespace odestudy
