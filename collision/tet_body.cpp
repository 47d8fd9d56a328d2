#include "odestudy/collision/tet_body.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "odestudy/collision/predicates.hpp"

namespace odestudy {

namespace {

// The outward faces of a positively oriented tet (v0, v1, v2, v3): face j is opposite v_j,
// ordered so that orient3d(face, v_j) < 0.
constexpr int kFace[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};

// Compressed rows from (row, value) pairs.
void build_rows(std::size_t rows, std::vector<std::array<std::uint32_t, 2>> pairs,
                std::vector<std::uint32_t>& start, std::vector<std::uint32_t>& values) {
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  start.assign(rows + 1, 0);
  for (const auto& p : pairs) ++start[p[0] + 1];
  for (std::size_t r = 0; r < rows; ++r) start[r + 1] += start[r];
  values.resize(pairs.size());
  for (std::size_t k = 0; k < pairs.size(); ++k) values[k] = pairs[k][1];
}

}  // namespace

TetBody::TetBody(std::span<const double> rest, std::vector<std::array<std::uint32_t, 4>> tets)
    : vertex_count_(rest.size() / 3), tets_(std::move(tets)) {
  if (rest.size() % 3 != 0) throw std::invalid_argument("TetBody: positions are not 3 per vertex");
  if (vertex_count_ >= std::size_t{1} << 31)
    throw std::invalid_argument("TetBody: too many vertices");
  struct Face {
    std::array<std::uint32_t, 3> key;  // sorted, to find the shared faces
    std::array<std::uint32_t, 3> oriented;
  };
  std::vector<Face> faces;
  faces.reserve(4 * tets_.size());
  std::vector<std::array<std::uint32_t, 2>> edges;
  edges.reserve(6 * tets_.size());
  for (std::size_t t = 0; t < tets_.size(); ++t) {
    const auto& tet = tets_[t];
    for (int i = 0; i < 4; ++i) {
      if (tet[i] >= vertex_count_) {
        throw std::invalid_argument("TetBody: tet " + std::to_string(t) + " has vertex " +
                                    std::to_string(tet[i]) + " of " +
                                    std::to_string(vertex_count_));
      }
      for (int j = i + 1; j < 4; ++j) {
        if (tet[i] == tet[j]) {
          throw std::invalid_argument("TetBody: tet " + std::to_string(t) + " repeats a vertex");
        }
        edges.push_back({std::min(tet[i], tet[j]), std::max(tet[i], tet[j])});
      }
    }
    if (orient3d(vertex_position(rest, tet[0]), vertex_position(rest, tet[1]),
                 vertex_position(rest, tet[2]), vertex_position(rest, tet[3])) <= 0) {
      throw std::invalid_argument("TetBody: tet " + std::to_string(t) +
                                  " is not positively oriented at the rest positions");
    }
    for (const auto& f : kFace) {
      Face face{{tet[f[0]], tet[f[1]], tet[f[2]]}, {tet[f[0]], tet[f[1]], tet[f[2]]}};
      std::sort(face.key.begin(), face.key.end());
      faces.push_back(face);
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  edges_ = edges;

  // The surface: faces met once.
  std::sort(faces.begin(), faces.end(), [](const Face& a, const Face& b) { return a.key < b.key; });
  for (std::size_t i = 0; i < faces.size();) {
    std::size_t j = i + 1;
    while (j < faces.size() && faces[j].key == faces[i].key) ++j;
    if (j - i == 1) surface_.push_back(faces[i].oriented);
    i = j;
  }

  std::vector<std::array<std::uint32_t, 2>> pairs;
  pairs.reserve(2 * edges.size());
  double length_sum = 0.0;
  for (const auto& e : edges) {
    pairs.push_back({e[0], e[1]});
    pairs.push_back({e[1], e[0]});
    length_sum += (vertex_position(rest, e[1]) - vertex_position(rest, e[0])).norm();
  }
  mean_rest_edge_length_ = edges.empty() ? 0.0 : length_sum / static_cast<double>(edges.size());
  build_rows(vertex_count_, std::move(pairs), neighbour_start_, neighbours_);

  pairs.clear();
  for (std::size_t s = 0; s < surface_.size(); ++s) {
    for (std::uint32_t v : surface_[s]) pairs.push_back({v, static_cast<std::uint32_t>(s)});
  }
  build_rows(vertex_count_, std::move(pairs), vertex_triangle_start_, vertex_triangles_);
}

bool TetBody::adjacent_or_equal(std::uint32_t v, std::uint32_t w) const {
  if (v == w) return true;
  const auto n = neighbours(v);
  return std::binary_search(n.begin(), n.end(), w);
}

Vec3 TetBody::vertex_normal(std::span<const double> x, std::uint32_t v) const {
  Vec3 sum = Vec3::Zero();
  for (std::uint32_t s : surface_triangles_of(v)) {
    const auto& t = surface_[s];
    const Vec3 t0 = vertex_position(x, t[0]);
    sum += (vertex_position(x, t[1]) - t0).cross(vertex_position(x, t[2]) - t0);
  }
  const double norm = sum.norm();
  return norm > 0.0 ? Vec3(sum / norm) : Vec3::Zero();
}

}  // namespace odestudy
