#include "odestudy/mesh/surface.hpp"

#include <fmt/format.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <ostream>

namespace odestudy::mesh {

double enclosed_volume(const TriangleMesh& s) {
  double v = 0.0;
  for (const auto& t : s.triangles)
    v += s.vertices[t[0]].dot(s.vertices[t[1]].cross(s.vertices[t[2]]));
  return v / 6.0;
}

Box3 bounding_box(const std::vector<Eigen::Vector3d>& points) {
  Box3 b{Eigen::Vector3d::Constant(HUGE_VAL), Eigen::Vector3d::Constant(-HUGE_VAL)};
  for (const auto& p : points) {
    b.lo = b.lo.cwiseMin(p);
    b.hi = b.hi.cwiseMax(p);
  }
  return b;
}

MeshInputError::MeshInputError(std::string parameter, std::string value, std::string detail)
    : InvalidParameter(
          fmt::format("parameter {}: invalid value '{}': {}", parameter, value, detail)),
      parameter_(std::move(parameter)),
      value_(std::move(value)),
      detail_(std::move(detail)) {}

namespace {

using Index = Eigen::Index;

struct HalfEdge {
  Index lo, hi;  // the undirected edge, lo < hi
  bool forward;  // traversed lo -> hi
  Index triangle;
};

// Boundary, non-manifold and inconsistently oriented edges, each with its first instance.
void check_edges(const TriangleMesh& s, const std::string& parameter, const std::string& value) {
  std::vector<HalfEdge> h;
  h.reserve(3 * s.triangles.size());
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const Index a = s.triangles[t][k], b = s.triangles[t][(k + 1) % 3];
      h.push_back({std::min(a, b), std::max(a, b), a < b, static_cast<Index>(t)});
    }
  }
  std::sort(h.begin(), h.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return std::tie(x.lo, x.hi, x.triangle) < std::tie(y.lo, y.hi, y.triangle);
  });
  long boundary = 0, nonmanifold = 0, flipped = 0;
  std::string first_boundary, first_nonmanifold, first_flipped;
  for (std::size_t i = 0; i < h.size();) {
    std::size_t j = i;
    while (j < h.size() && h[j].lo == h[i].lo && h[j].hi == h[i].hi) ++j;
    const std::size_t uses = j - i;
    if (uses == 1 && boundary++ == 0) {
      first_boundary = fmt::format("the first between vertices {} and {}", h[i].lo, h[i].hi);
    } else if (uses > 2 && nonmanifold++ == 0) {
      first_nonmanifold = fmt::format("the first between vertices {} and {}, in {} triangles",
                                      h[i].lo, h[i].hi, uses);
    } else if (uses == 2 && h[i].forward == h[i + 1].forward && flipped++ == 0) {
      first_flipped = fmt::format("the first between vertices {} and {}, in triangles {} and {}",
                                  h[i].lo, h[i].hi, h[i].triangle, h[i + 1].triangle);
    }
    i = j;
  }
  std::vector<std::string> faults;
  if (boundary > 0)
    faults.push_back(fmt::format("not closed: {} boundary edge{} ({})", boundary,
                                 boundary == 1 ? "" : "s", first_boundary));
  if (nonmanifold > 0)
    faults.push_back(fmt::format("not a 2-manifold: {} edge{} in more than two triangles ({})",
                                 nonmanifold, nonmanifold == 1 ? "" : "s", first_nonmanifold));
  if (!faults.empty())
    throw MeshInputError(parameter, value, fmt::format("{}", fmt::join(faults, "; ")));
  if (flipped > 0)
    throw MeshInputError(
        parameter, value,
        fmt::format("not consistently oriented: {} edge{} traversed in the same direction by "
                    "both of {} triangles ({})",
                    flipped, flipped == 1 ? " is" : "s are", flipped == 1 ? "its" : "their",
                    first_flipped));
}

// With every edge in two oppositely oriented triangles, the triangles around a vertex v form
// fans: triangle (v, a, b) links a to b, and the links are a permutation of v's neighbours.
// One cycle is one fan (a disc around v); more cycles are surfaces touching only at v.
void check_vertex_fans(const TriangleMesh& s, const std::string& parameter,
                       const std::string& value) {
  struct Link {
    Index v, from, to;
  };
  std::vector<Link> links;
  links.reserve(3 * s.triangles.size());
  for (const auto& t : s.triangles)
    for (int k = 0; k < 3; ++k) links.push_back({t[k], t[(k + 1) % 3], t[(k + 2) % 3]});
  std::sort(links.begin(), links.end(), [](const Link& x, const Link& y) {
    return std::tie(x.v, x.from) < std::tie(y.v, y.from);
  });
  std::vector<char> seen;
  for (std::size_t i = 0; i < links.size();) {
    std::size_t j = i;
    while (j < links.size() && links[j].v == links[i].v) ++j;
    auto next = [&](Index from) {
      auto it = std::lower_bound(links.begin() + static_cast<std::ptrdiff_t>(i),
                                 links.begin() + static_cast<std::ptrdiff_t>(j), from,
                                 [](const Link& l, Index f) { return l.from < f; });
      return static_cast<std::size_t>(it - links.begin());
    };
    seen.assign(j - i, 0);
    long fans = 0;
    for (std::size_t k = i; k < j; ++k) {
      if (seen[k - i]) continue;
      ++fans;
      for (std::size_t m = k; !seen[m - i]; m = next(links[m].to)) seen[m - i] = 1;
    }
    if (fans > 1)
      throw MeshInputError(parameter, value,
                           fmt::format("not a 2-manifold: vertex {} joins {} separate fans of "
                                       "triangles (surfaces touching at a point)",
                                       links[i].v, fans));
    i = j;
  }
}

}  // namespace

TriangleMesh checked_topology(TriangleMesh s, const std::string& parameter,
                              const std::string& value) {
  if (s.triangles.empty()) throw MeshInputError(parameter, value, "empty: no triangles");
  const Index nv = static_cast<Index>(s.vertices.size());
  std::vector<Index> renumber(s.vertices.size(), -1);
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    auto& tri = s.triangles[t];
    for (int k = 0; k < 3; ++k) {
      if (tri[k] < 0 || tri[k] >= nv)
        throw MeshInputError(parameter, value,
                             fmt::format("triangle {} refers to vertex {}, but there are {} "
                                         "vertices",
                                         t, tri[k], nv));
      if (tri[k] == tri[(k + 1) % 3])
        throw MeshInputError(parameter, value,
                             fmt::format("degenerate: triangle {} repeats vertex {}", t, tri[k]));
    }
  }
  // Vertices no triangle uses are not part of the surface: drop them, keeping the order.
  for (const auto& tri : s.triangles)
    for (Index v : tri) renumber[v] = 0;
  Index used = 0;
  for (std::size_t v = 0; v < s.vertices.size(); ++v) {
    if (renumber[v] < 0) continue;
    if (!s.vertices[v].allFinite())
      throw MeshInputError(parameter, value,
                           fmt::format("vertex {} has a non-finite coordinate", v));
    s.vertices[used] = s.vertices[v];
    renumber[v] = used++;
  }
  s.vertices.resize(used);
  for (auto& tri : s.triangles)
    for (Index& v : tri) v = renumber[v];
  check_edges(s, parameter, value);
  check_vertex_fans(s, parameter, value);
  return s;
}

void write_off(const TriangleMesh& s, std::ostream& out) {
  out << "OFF\n" << s.vertices.size() << ' ' << s.triangles.size() << " 0\n";
  for (const auto& p : s.vertices) out << fmt::format("{} {} {}\n", p.x(), p.y(), p.z());
  for (const auto& t : s.triangles) out << fmt::format("3 {} {} {}\n", t[0], t[1], t[2]);
}

void write_obj(const TriangleMesh& s, std::ostream& out) {
  for (const auto& p : s.vertices) out << fmt::format("v {} {} {}\n", p.x(), p.y(), p.z());
  for (const auto& t : s.triangles)
    out << fmt::format("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
}

namespace {

Eigen::Vector3d unit_normal(const TriangleMesh& s, const std::array<Index, 3>& t) {
  const Eigen::Vector3d n =
      (s.vertices[t[1]] - s.vertices[t[0]]).cross(s.vertices[t[2]] - s.vertices[t[0]]);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

}  // namespace

void write_stl_ascii(const TriangleMesh& s, std::ostream& out) {
  out << "solid odestudy\n";
  for (const auto& t : s.triangles) {
    const Eigen::Vector3d n = unit_normal(s, t);
    out << fmt::format("facet normal {} {} {}\n outer loop\n", n.x(), n.y(), n.z());
    for (Index v : t) {
      const Eigen::Vector3d& p = s.vertices[v];
      out << fmt::format("  vertex {} {} {}\n", p.x(), p.y(), p.z());
    }
    out << " endloop\nendfacet\n";
  }
  out << "endsolid odestudy\n";
}

// Binary STL: an 80-byte header (which must not start with "solid"), the triangle count as a
// little-endian uint32, and per triangle 12 little-endian floats (normal, three corners) and a
// 2-byte attribute count. Written for a little-endian machine (x86-64, ARM64).
void write_stl_binary(const TriangleMesh& s, std::ostream& out) {
  char header[80] = {};
  std::memcpy(header, "binary STL written by odestudy", 30);
  out.write(header, sizeof header);
  const auto count = static_cast<std::uint32_t>(s.triangles.size());
  out.write(reinterpret_cast<const char*>(&count), sizeof count);
  for (const auto& t : s.triangles) {
    float record[12];
    const Eigen::Vector3d n = unit_normal(s, t);
    for (int a = 0; a < 3; ++a) record[a] = static_cast<float>(n[a]);
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) record[3 + 3 * k + a] = static_cast<float>(s.vertices[t[k]][a]);
    out.write(reinterpret_cast<const char*>(record), sizeof record);
    const std::uint16_t attributes = 0;
    out.write(reinterpret_cast<const char*>(&attributes), sizeof attributes);
  }
}

}  // namespace odestudy::mesh
