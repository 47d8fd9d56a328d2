#include "odestudy/collision/box_mesh.hpp"

#include <stdexcept>

#include "odestudy/collision/predicates.hpp"

namespace odestudy {

TetMeshData box_tet_mesh(const std::array<int, 3>& cells, const Vec3& lo, const Vec3& hi,
                         const CellMask& keep) {
  for (int a = 0; a < 3; ++a) {
    if (cells[a] < 1) throw std::invalid_argument("box_tet_mesh: fewer than one cell on an axis");
    if (!(lo[a] < hi[a])) throw std::invalid_argument("box_tet_mesh: empty box");
  }
  const int nx = cells[0], ny = cells[1], nz = cells[2];
  const auto grid_index = [&](int i, int j, int k) {
    return static_cast<std::size_t>(i) +
           static_cast<std::size_t>(nx + 1) *
               (static_cast<std::size_t>(j) + static_cast<std::size_t>(ny + 1) * k);
  };
  const std::size_t grid_vertices = grid_index(0, 0, nz + 1);
  constexpr std::uint32_t kUnused = ~std::uint32_t{0};
  std::vector<std::uint32_t> index(grid_vertices, kUnused);
  // The six orderings of the axes.
  constexpr int kOrder[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  std::vector<std::array<std::size_t, 4>> grid_tets;
  for (int k = 0; k < nz; ++k) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        if (keep && !keep(i, j, k)) continue;
        for (const auto& order : kOrder) {
          std::array<int, 3> c = {i, j, k};
          std::array<std::size_t, 4> tet;
          tet[0] = grid_index(c[0], c[1], c[2]);
          for (int step = 0; step < 3; ++step) {
            ++c[order[step]];
            tet[step + 1] = grid_index(c[0], c[1], c[2]);
          }
          grid_tets.push_back(tet);
          for (std::size_t v : tet) index[v] = 0;
        }
      }
    }
  }
  TetMeshData mesh;
  std::uint32_t next = 0;
  for (int k = 0; k <= nz; ++k) {
    for (int j = 0; j <= ny; ++j) {
      for (int i = 0; i <= nx; ++i) {
        const std::size_t g = grid_index(i, j, k);
        if (index[g] == kUnused) continue;
        index[g] = next++;
        const std::array<int, 3> ijk = {i, j, k};
        for (int a = 0; a < 3; ++a) {
          // The last layer exactly at hi.
          mesh.x.push_back(ijk[a] == cells[a] ? hi[a]
                                              : lo[a] + (hi[a] - lo[a]) * ijk[a] / cells[a]);
        }
      }
    }
  }
  mesh.tets.reserve(grid_tets.size());
  for (const auto& g : grid_tets) {
    std::array<std::uint32_t, 4> t = {index[g[0]], index[g[1]], index[g[2]], index[g[3]]};
    // Half of the orderings are odd permutations: swap two vertices to orient them positively.
    if (orient3d(vertex_position(mesh.x, t[0]), vertex_position(mesh.x, t[1]),
                 vertex_position(mesh.x, t[2]), vertex_position(mesh.x, t[3])) < 0) {
      std::swap(t[2], t[3]);
    }
    mesh.tets.push_back(t);
  }
  return mesh;
}

}  // namespace odestudy
