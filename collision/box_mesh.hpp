// Structured tet meshes for tests, benchmarks and simple scenes: a box [lo, hi] divided into
// nx x ny x nz cells, each split into six tets around its diagonal from the cell's corner
// (0, 0, 0) to (1, 1, 1) (the Kuhn or Freudenthal split: tet k is the path 000 -> e_a ->
// e_a + e_b -> 111 for the k-th ordering (a, b, c) of the axes). Every cell is split the same
// way, so neighbouring cells share their face diagonals and the mesh is conforming; each cell
// has 19 edges (12 sides, 6 face diagonals, 1 body diagonal), and its tets are positively
// oriented. An optional mask keeps only some cells (an L-shape, a slab with a hole); the
// vertices of no kept cell are dropped, the rest keep the order i + (nx+1) (j + (ny+1) k).
#pragma once

#include <array>
#include <functional>

#include "odestudy/collision/tet_body.hpp"

namespace odestudy {

using CellMask = std::function<bool(int i, int j, int k)>;

// Throws std::invalid_argument for a count below 1 or an empty box (lo >= hi on an axis).
TetMeshData box_tet_mesh(const std::array<int, 3>& cells, const Vec3& lo, const Vec3& hi,
                         const CellMask& keep = {});

}  // namespace odestudy
