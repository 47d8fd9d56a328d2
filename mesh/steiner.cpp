#include "odestudy/mesh/steiner.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "odestudy/mesh/random.hpp"

namespace odestudy::mesh {

using Eigen::Index;
using Eigen::Vector3d;

Vector3d SteinerGrid::node(Index i, Index j, Index k) const {
  const std::uint64_t base = 3 * key(i, j, k);
  Vector3d u;
  for (int a = 0; a < 3; ++a) u[a] = SplitMix64::unit(SplitMix64::at(seed, base + a)) - 0.5;
  return origin +
         spacing *
             Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)) +
         (jitter * spacing) * u;
}

double cover_radius(double spacing, double jitter) {
  return 1.01 * std::sqrt(3.0) * (1.0 + jitter) * spacing;
}

SteinerGrid steiner_grid(const Box3& box, double spacing, double margin, double jitter,
                         std::uint64_t seed, Index max_nodes) {
  // Nodes along each axis at spacing h, the margin growing with h as it does with the spacing.
  auto steps_at = [&](double h) -> Eigen::Array3d {
    const Vector3d extent = box.hi - box.lo + Vector3d::Constant(2 * margin * h / spacing);
    return (extent / h).array().floor() + 1.0;
  };
  const Eigen::Array3d steps = steps_at(spacing);
  const double nodes = steps.prod();
  if (!(nodes <= static_cast<double>(max_nodes))) {
    // The smallest spacing (to 3 digits, rounded up) whose grid fits: bisection in log h.
    double lo = spacing, hi = spacing;
    while (!(steps_at(hi).prod() <= static_cast<double>(max_nodes))) hi *= 2;
    for (int it = 0; it < 60; ++it) {
      const double mid = std::sqrt(lo * hi);
      (steps_at(mid).prod() <= static_cast<double>(max_nodes) ? hi : lo) = mid;
    }
    const double unit = std::pow(10.0, std::floor(std::log10(hi)) - 2);
    const double suggested = std::ceil(hi / unit) * unit;
    throw MeshInputError(
        "spacing", fmt::format("{}", spacing),
        fmt::format("the Steiner grid over the bounding box {:.4g} x {:.4g} x {:.4g} (grown by "
                    "the layer and the covering radius) would have {:.3g} nodes, more than "
                    "max_grid_nodes = {}; choose spacing >= {:.3g} or raise max_grid_nodes",
                    box.hi.x() - box.lo.x(), box.hi.y() - box.lo.y(), box.hi.z() - box.lo.z(),
                    nodes, max_nodes, suggested));
  }
  SteinerGrid g;
  g.origin = box.lo - Vector3d::Constant(margin);
  for (int a = 0; a < 3; ++a) g.n[a] = static_cast<Index>(steps[a]);
  g.spacing = spacing;
  g.jitter = jitter;
  g.seed = seed;
  return g;
}

namespace {

void add_point(SteinerPoints& out, const Vector3d& p, std::uint64_t key, bool inside) {
  out.points.push_back(p);
  out.in_layer.push_back(inside ? 0 : 1);
  out.keys.push_back(key);
  ++(inside ? out.inside : out.layer);
}

}  // namespace

SteinerPoints steiner_points(const SteinerGrid& grid, const Box3& surface_box,
                             const SurfaceQuery& query, double layer_thickness) {
  SteinerPoints out;
  out.grid_nodes = grid.n[0] * grid.n[1] * grid.n[2];
  // Outside the box grown by L a node is outside the surface and farther than L from it.
  const Vector3d lo = surface_box.lo - Vector3d::Constant(layer_thickness);
  const Vector3d hi = surface_box.hi + Vector3d::Constant(layer_thickness);
  const double layer2 = layer_thickness * layer_thickness;
  for (Index k = 0; k < grid.n[2]; ++k) {
    for (Index j = 0; j < grid.n[1]; ++j) {
      for (Index i = 0; i < grid.n[0]; ++i) {
        const Vector3d p = grid.node(i, j, k);
        if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) continue;
        const bool inside = query.side(p) == Side::inside;
        if (inside || query.squared_distance(p) <= layer2)
          add_point(out, p, grid.key(i, j, k), inside);
      }
    }
  }
  return out;
}

Index cover_vertices(const SteinerGrid& grid, const SurfaceQuery& query,
                     const std::vector<Vector3d>& centres, double radius, SteinerPoints& points) {
  std::unordered_set<std::uint64_t> present(points.keys.begin(), points.keys.end());
  const Index before = static_cast<Index>(points.points.size());
  // A node within `radius` of c has its unjittered position within radius + jitter s sqrt 3 / 2.
  const double reach = radius + grid.jitter * grid.spacing;
  for (const Vector3d& c : centres) {
    Index lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::max<Index>(
          0, static_cast<Index>(std::floor((c[a] - reach - grid.origin[a]) / grid.spacing)));
      hi[a] = std::min<Index>(
          grid.n[a] - 1,
          static_cast<Index>(std::ceil((c[a] + reach - grid.origin[a]) / grid.spacing)));
    }
    for (Index k = lo[2]; k <= hi[2]; ++k) {
      for (Index j = lo[1]; j <= hi[1]; ++j) {
        for (Index i = lo[0]; i <= hi[0]; ++i) {
          const std::uint64_t key = grid.key(i, j, k);
          if (present.count(key)) continue;
          const Vector3d p = grid.node(i, j, k);
          if ((p - c).norm() > radius) continue;
          present.insert(key);
          add_point(points, p, key, query.side(p) == Side::inside);
        }
      }
    }
  }
  return static_cast<Index>(points.points.size()) - before;
}

}  // namespace odestudy::mesh
