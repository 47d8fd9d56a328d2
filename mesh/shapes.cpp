#include "odestudy/mesh/shapes.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <stdexcept>

namespace odestudy::mesh {

namespace {

using Index = Eigen::Index;
using std::numbers::pi;

Index cells(double length, double spacing, Index at_least) {
  return std::max<Index>(at_least, static_cast<Index>(std::ceil(length / spacing)));
}

}  // namespace

TriangleMesh sphere_surface(double radius, double spacing) {
  // The icosahedron: (0, +-1, +-g), (+-1, +-g, 0), (+-g, 0, +-1), g the golden ratio.
  const double g = std::numbers::phi;
  const std::vector<Eigen::Vector3d> corners = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0},
                                                {0, -1, g}, {0, 1, g}, {0, -1, -g}, {0, 1, -g},
                                                {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  const std::vector<std::array<Index, 3>> faces = {
      {0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  const Index f = cells(radius / std::sin(2 * pi / 5), spacing, 1);
  // A point of face (A, B, C) is (wA A + wB B + wC C) / f with integer weights summing to f.
  // Keyed by its (corner, weight) pairs in corner order, a point on a shared edge or corner is
  // one vertex, computed the same way from whichever face reaches it.
  TriangleMesh s;
  std::map<std::array<Index, 6>, Index> index_of;
  auto vertex = [&](const std::array<Index, 3>& face, Index wb, Index wc) {
    std::vector<std::pair<Index, Index>> terms;
    const std::pair<Index, Index> all[3] = {{face[0], f - wb - wc}, {face[1], wb}, {face[2], wc}};
    for (const auto& [c, w] : all)
      if (w != 0) terms.emplace_back(c, w);
    std::sort(terms.begin(), terms.end());
    std::array<Index, 6> key;
    key.fill(-1);
    for (std::size_t k = 0; k < terms.size(); ++k) {
      key[2 * k] = terms[k].first;
      key[2 * k + 1] = terms[k].second;
    }
    auto [it, inserted] = index_of.emplace(key, static_cast<Index>(s.vertices.size()));
    if (inserted) {
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      for (const auto& [c, w] : terms) p += static_cast<double>(w) * corners[c];
      s.vertices.push_back(radius * p.normalized());
    }
    return it->second;
  };
  for (const auto& face : faces) {
    for (Index i = 0; i < f; ++i) {        // i: steps towards B
      for (Index j = 0; i + j < f; ++j) {  // j: steps towards C
        const Index a = vertex(face, i, j), b = vertex(face, i + 1, j), c = vertex(face, i, j + 1);
        s.triangles.push_back({a, b, c});
        if (i + j + 1 < f) s.triangles.push_back({b, vertex(face, i + 1, j + 1), c});
      }
    }
  }
  return s;
}

TriangleMesh box_surface(const Eigen::Vector3d& half_extents, double spacing) {
  const std::array<Index, 3> n = {cells(2 * half_extents.x(), spacing, 1),
                                  cells(2 * half_extents.y(), spacing, 1),
                                  cells(2 * half_extents.z(), spacing, 1)};
  TriangleMesh s;
  std::map<std::array<Index, 3>, Index> index_of;
  auto vertex = [&](const std::array<Index, 3>& ijk) {
    auto [it, inserted] = index_of.emplace(ijk, static_cast<Index>(s.vertices.size()));
    if (inserted) {
      Eigen::Vector3d p;
      for (int a = 0; a < 3; ++a)
        p[a] = ijk[a] == n[a] ? half_extents[a]
                              : -half_extents[a] + 2 * half_extents[a] * ijk[a] / n[a];
      s.vertices.push_back(p);
    }
    return it->second;
  };
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;  // (a, b, c) cyclic: e_b x e_c = e_a
    for (const Index side : {Index{0}, n[a]}) {
      for (Index u = 0; u < n[b]; ++u) {
        for (Index v = 0; v < n[c]; ++v) {
          std::array<Index, 4> q;
          const Index du[4] = {0, 1, 1, 0}, dv[4] = {0, 0, 1, 1};
          for (int k = 0; k < 4; ++k) {
            std::array<Index, 3> ijk{};
            ijk[a] = side;
            ijk[b] = u + du[k];
            ijk[c] = v + dv[k];
            q[k] = vertex(ijk);
          }
          // (u, v) -> (u+1, v) -> (u+1, v+1) is counter-clockwise seen from +e_a.
          if (side == 0) std::swap(q[1], q[3]);
          s.triangles.push_back({q[0], q[1], q[2]});
          s.triangles.push_back({q[0], q[2], q[3]});
        }
      }
    }
  }
  return s;
}

TriangleMesh torus_surface(double major_radius, double minor_radius, double spacing) {
  const Index nu = cells(2 * pi * (major_radius + minor_radius), spacing, 8);
  const Index nv = cells(2 * pi * minor_radius, spacing, 6);
  TriangleMesh s;
  for (Index j = 0; j < nv; ++j) {
    const double v = 2 * pi * static_cast<double>(j) / static_cast<double>(nv);
    for (Index i = 0; i < nu; ++i) {
      const double u = 2 * pi * static_cast<double>(i) / static_cast<double>(nu);
      const double rho = major_radius + minor_radius * std::cos(v);
      s.vertices.emplace_back(rho * std::cos(u), rho * std::sin(u), minor_radius * std::sin(v));
    }
  }
  auto at = [&](Index i, Index j) { return (i % nu) + nu * (j % nv); };
  // d/du x d/dv points outward, so (u, v) -> (u+1, v) -> (u+1, v+1) is counter-clockwise.
  for (Index j = 0; j < nv; ++j) {
    for (Index i = 0; i < nu; ++i) {
      s.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      s.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  }
  return s;
}

namespace {

constexpr double kRadius = 1.0;               // sphere
constexpr double kHalf[3] = {1.0, 0.5, 0.5};  // box
constexpr double kMajor = 1.0, kMinor = 0.4;  // torus

}  // namespace

BuiltinShape builtin_shape(const std::string& name, double spacing) {
  if (name == "sphere")
    return {sphere_surface(kRadius, spacing), 4.0 / 3.0 * pi * std::pow(kRadius, 3)};
  if (name == "box")
    return {box_surface({kHalf[0], kHalf[1], kHalf[2]}, spacing),
            8 * kHalf[0] * kHalf[1] * kHalf[2]};
  if (name == "torus")
    return {torus_surface(kMajor, kMinor, spacing), 2 * pi * pi * kMajor * kMinor * kMinor};
  throw std::invalid_argument("builtin_shape: unknown shape '" + name + "'");
}

Box3 builtin_bounds(const std::string& name) {
  const Eigen::Vector3d half = name == "sphere" ? Eigen::Vector3d::Constant(kRadius)
                               : name == "box"
                                   ? Eigen::Vector3d(kHalf[0], kHalf[1], kHalf[2])
                                   : Eigen::Vector3d(kMajor + kMinor, kMajor + kMinor, kMinor);
  return {-half, half};
}

}  // namespace odestudy::mesh
