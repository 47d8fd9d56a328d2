#include "odestudy/mesh/tet_mesh.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <deque>
#include <numbers>

#include "odestudy/mesh/delaunay.hpp"
#include "odestudy/mesh/shapes.hpp"
#include "odestudy/mesh/steiner.hpp"
#include "odestudy/mesh/surface_io.hpp"

namespace odestudy::mesh {

using Eigen::Index;
using Eigen::Vector3d;

std::vector<ParameterSpec> mesh_parameter_specs() {
  const MeshOptions d;
  return {
      ParameterSpec::choice("shape", {"sphere", "box", "torus", "mesh"}, 0,
                            "the body: the unit sphere, the box 2 x 1 x 1, the torus R = 1, "
                            "r = 0.4, or a user's surface (mesh, with file)"),
      ParameterSpec::text("file", "", "a closed, oriented triangle mesh (.off, .obj, .stl)",
                          "the surface for shape=mesh"),
      ParameterSpec::positive("scale", d.scale,
                              "metres per unit of the mesh: positions are multiplied by it "
                              "after meshing"),
      ParameterSpec::positive("spacing", d.spacing,
                              "Steiner grid spacing, in the mesh's own units (before scale)"),
      ParameterSpec::real("layer", d.layer, 0.0, 10.0, false,
                          "thickness of the point layer outside the surface, in spacings"),
      ParameterSpec::real("jitter", d.jitter, 0.0, 1.0, false,
                          "random offset of each grid point, in spacings (uniform in "
                          "+-jitter/2 per axis)"),
      ParameterSpec::integer("seed", static_cast<long>(d.seed), 0, 1L << 53,
                             "seed of the jitter (SplitMix64)"),
      ParameterSpec::positive("density", 1000.0,
                              "kg/m^3: each tet's mass density x volume, a quarter to each "
                              "corner"),
      ParameterSpec::real("min_radius_ratio", d.min_radius_ratio, 0.0, 1.0, false,
                          "boundary tets with a radius ratio 3 r_in / R below it are dropped"),
      ParameterSpec::flag("cover_surface", d.cover_surface,
                          "add the grid points near surface vertices that lie outside the "
                          "points' hull (sharp corners), so that every vertex is in a tet"),
      ParameterSpec::integer("max_grid_nodes", d.max_grid_nodes, 1, 1'000'000'000,
                             "largest Steiner grid the mesher builds (nodes over the surface's "
                             "grown bounding box)"),
  };
}

MeshOptions mesh_options(const Parameters& p) {
  MeshOptions o;
  o.shape = p.choice("shape");
  o.file = p.string("file");
  o.scale = p.real("scale");
  o.spacing = p.real("spacing");
  o.layer = p.real("layer");
  o.jitter = p.real("jitter");
  o.seed = static_cast<std::uint64_t>(p.integer("seed"));
  o.min_radius_ratio = p.real("min_radius_ratio");
  o.cover_surface = p.flag("cover_surface");
  o.max_grid_nodes = p.integer("max_grid_nodes");
  if (o.shape == "mesh" && o.file.empty())
    throw MeshInputError("shape", o.shape,
                         "needs the surface: --set file=PATH (.off, .obj or .stl)");
  if (o.shape != "mesh" && !o.file.empty())
    throw MeshInputError(
        "file", o.file,
        fmt::format("given with the built-in shape={}; a file needs shape=mesh", o.shape));
  return o;
}

namespace {

// Adds the wall and CPU time since the last lap to one phase of each timing.
class PhaseClock {
 public:
  PhaseClock(MeshTimings& wall, MeshTimings& cpu) : wall_(wall), cpu_(cpu) {
    read(wall_t_, cpu_t_);
  }
  void lap(double MeshTimings::*phase) {
    double w = 0, c = 0;
    read(w, c);
    wall_.*phase += w - wall_t_;
    cpu_.*phase += c - cpu_t_;
    wall_t_ = w;
    cpu_t_ = c;
  }

 private:
  static void read(double& wall, double& cpu) {
    wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    cpu = static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  }
  MeshTimings& wall_;
  MeshTimings& cpu_;
  double wall_t_ = 0, cpu_t_ = 0;
};

Vector3d centroid(const std::vector<Vector3d>& x, const std::array<Index, 4>& t) {
  return 0.25 * (x[t[0]] + x[t[1]] + x[t[2]] + x[t[3]]);
}

TetQuality quality_of(const std::vector<Vector3d>& x, const std::array<Index, 4>& t) {
  return tet_quality(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
}

std::array<double, 4> weights_in(const std::vector<Vector3d>& x, const std::array<Index, 4>& t,
                                 const Vector3d& p) {
  return barycentric(p, x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
}

// The grid reaches past the surface's box by the layer, or by the covering radius when that
// is larger, and one spacing more (so that every point within it is near a node).
double grid_margin(const MeshOptions& o) {
  return std::max(o.layer * o.spacing, cover_radius(o.spacing, o.jitter)) + o.spacing;
}

// The unique edges (i < j, ascending) of the tets: each tet's six pairs bucketed by their
// lower vertex (counting sort), each bucket (a vertex's few upper neighbours) sorted and
// deduplicated, instead of one sort of all 6 n pairs.
std::vector<std::array<Index, 2>> unique_edges(const std::vector<std::array<Index, 4>>& tets,
                                               Index vertices) {
  std::vector<Index> start(static_cast<std::size_t>(vertices) + 1, 0);
  auto pairs = [&](auto&& visit) {
    for (const auto& t : tets)
      for (int a = 0; a < 4; ++a)
        for (int b = a + 1; b < 4; ++b) visit(std::min(t[a], t[b]), std::max(t[a], t[b]));
  };
  pairs([&](Index i, Index) { ++start[i + 1]; });
  for (std::size_t v = 0; v < static_cast<std::size_t>(vertices); ++v) start[v + 1] += start[v];
  std::vector<Index> upper(static_cast<std::size_t>(start.back()));
  std::vector<Index> fill(start.begin(), start.end() - 1);
  pairs([&](Index i, Index j) { upper[fill[i]++] = j; });
  std::vector<std::array<Index, 2>> edges;
  for (Index i = 0; i < vertices; ++i) {
    const auto first = upper.begin() + start[i], last = upper.begin() + start[i + 1];
    std::sort(first, last);
    for (auto it = first; it != last; ++it)
      if (it == first || *it != *(it - 1)) edges.push_back({i, *it});
  }
  return edges;
}

}  // namespace

TetMesh build_tet_mesh(const MeshOptions& o) {
  MeshTimings wall, cpu;
  PhaseClock clock(wall, cpu);
  // A built-in shape's resolution follows the spacing: refuse a spacing too fine before the
  // surface is made.
  if (o.shape != "mesh")
    steiner_grid(builtin_bounds(o.shape), o.spacing, grid_margin(o), o.jitter, o.seed,
                 o.max_grid_nodes);
  TriangleMesh surface =
      o.shape == "mesh"
          ? read_surface(o.file)
          : checked_surface(builtin_shape(o.shape, o.spacing).surface, "shape", o.shape);
  clock.lap(&MeshTimings::surface);
  TetMesh m = build_tet_mesh(std::move(surface), o);
  m.seconds.surface += wall.surface;
  m.cpu_seconds.surface += cpu.surface;
  return m;
}

TetMesh build_tet_mesh(TriangleMesh surface, const MeshOptions& o) {
  TetMesh m;
  PhaseClock clock(m.seconds, m.cpu_seconds);
  const SurfaceQuery query(surface);
  clock.lap(&MeshTimings::surface);

  // 2. Steiner points.
  const double thickness = o.layer * o.spacing;
  const Box3 box = bounding_box(surface.vertices);
  const SteinerGrid grid =
      steiner_grid(box, o.spacing, grid_margin(o), o.jitter, o.seed, o.max_grid_nodes);
  SteinerPoints steiner = steiner_points(grid, box, query, thickness);
  m.stats.grid_nodes = steiner.grid_nodes;
  m.stats.steiner_inside = steiner.inside;
  m.stats.steiner_layer = steiner.layer;
  const std::vector<Vector3d>& x = steiner.points;
  clock.lap(&MeshTimings::points);

  // 3. Delaunay tets, and the tets containing each surface vertex. Vertices outside the
  // points' hull (at sharp corners) get the nodes around them, and the points are
  // triangulated again.
  DelaunayTets dt = delaunay_tetrahedralize(x, surface.vertices);
  std::vector<Vector3d> uncovered;
  for (std::size_t s = 0; s < surface.vertices.size(); ++s)
    if (dt.containing[s].empty()) uncovered.push_back(surface.vertices[s]);
  if (!uncovered.empty() && o.cover_surface) {
    clock.lap(&MeshTimings::delaunay);
    m.stats.added_for_surface =
        cover_vertices(grid, query, uncovered, cover_radius(o.spacing, o.jitter), steiner);
    clock.lap(&MeshTimings::points);
    dt = delaunay_tetrahedralize(x, surface.vertices);
  }
  const Index n_tets = static_cast<Index>(dt.tets.size());
  m.stats.delaunay_tets = n_tets;
  if (n_tets == 0)
    throw MeshInputError(
        "spacing", fmt::format("{}", o.spacing),
        fmt::format("{} Steiner points make no tet; choose a smaller spacing", x.size()));
  clock.lap(&MeshTimings::delaunay);

  // 4. Keep the tets whose centroid lies inside the surface grown by the layer.
  std::vector<char> keep(dt.tets.size());
  for (Index k = 0; k < n_tets; ++k) {
    const Vector3d c = centroid(x, dt.tets[k]);
    keep[k] = query.side(c) == Side::inside || query.squared_distance(c) <= thickness * thickness;
    m.stats.dropped_outside += !keep[k];
  }
  clock.lap(&MeshTimings::select);

  std::vector<TetQuality> quality(dt.tets.size());
  for (Index k = 0; k < n_tets; ++k) quality[k] = quality_of(x, dt.tets[k]);

  // 5. Anchor each surface vertex in the containing tet with the largest smallest weight,
  // preferring kept tets; ties go to the lower index (the candidates are ascending).
  std::vector<char> anchors(dt.tets.size(), 0);
  m.embedding.resize(surface.vertices.size());
  for (std::size_t s = 0; s < surface.vertices.size(); ++s) {
    const Vector3d& p = surface.vertices[s];
    Index best = -1;
    std::array<double, 4> best_w{};
    for (Index k : dt.containing[s]) {
      if (!(quality[k].volume > 0)) continue;
      const std::array<double, 4> w = weights_in(x, dt.tets[k], p);
      const double w_min = *std::min_element(w.begin(), w.end());
      const double b_min = best < 0 ? 0.0 : *std::min_element(best_w.begin(), best_w.end());
      if (best < 0 || keep[k] > keep[best] || (keep[k] == keep[best] && w_min > b_min)) {
        best = k;
        best_w = w;
      }
    }
    if (best < 0)
      throw MeshInputError(
          "layer", fmt::format("{}", o.layer),
          fmt::format("surface vertex {} at ({:.6g}, {:.6g}, {:.6g}) lies in no tet: outside the "
                      "convex hull of the Steiner points{}",
                      s, p.x(), p.y(), p.z(),
                      o.cover_surface ? "" : "; accepted: cover_surface=true, or a thicker layer"));
    if (!keep[best]) {
      keep[best] = 1;
      ++m.stats.kept_for_surface;
    }
    anchors[best] = 1;
    m.embedding[s] = {best, best_w};
  }

  // 6. Peel slivers off the boundary of the kept set; drop round-off-flat tets anywhere.
  auto on_boundary = [&](Index k) {
    for (Index n : dt.neighbours[k])
      if (n < 0 || !keep[n]) return true;
    return false;
  };
  auto candidate = [&](Index k) {
    return keep[k] && !anchors[k] &&
           (!(quality[k].volume > 0) || quality[k].radius_ratio < o.min_radius_ratio);
  };
  std::deque<Index> queue;
  for (Index k = 0; k < n_tets; ++k)
    if (candidate(k)) queue.push_back(k);
  while (!queue.empty()) {
    const Index k = queue.front();
    queue.pop_front();
    if (!candidate(k)) continue;
    const bool flat = !(quality[k].volume > 0);
    if (!flat && !on_boundary(k)) continue;
    keep[k] = 0;
    ++(flat ? m.stats.dropped_flat : m.stats.dropped_slivers);
    for (Index n : dt.neighbours[k])
      if (n >= 0 && candidate(n)) queue.push_back(n);
  }

  // 7. Compact: the vertices of kept tets in point order, the kept tets in canonical order.
  std::vector<Index> vertex_of(x.size(), -1), tet_of(dt.tets.size(), -1);
  for (Index k = 0; k < n_tets; ++k)
    if (keep[k])
      for (Index v : dt.tets[k]) vertex_of[v] = 0;
  for (std::size_t v = 0; v < x.size(); ++v) {
    if (vertex_of[v] < 0) continue;
    vertex_of[v] = static_cast<Index>(m.vertices.size());
    m.vertices.push_back(o.scale * x[v]);
    m.vertex_in_layer.push_back(steiner.in_layer[v]);
  }
  m.stats.unused_points = static_cast<Index>(x.size() - m.vertices.size());
  for (Index k = 0; k < n_tets; ++k) {
    if (!keep[k]) continue;
    tet_of[k] = static_cast<Index>(m.tets.size());
    std::array<Index, 4> tet;
    for (int c = 0; c < 4; ++c) tet[c] = vertex_of[dt.tets[k][c]];
    m.tets.push_back(tet);
  }
  for (auto& e : m.embedding) e.tet = tet_of[e.tet];
  m.lumped_volume.assign(m.vertices.size(), 0.0);
  m.tet_volumes.reserve(m.tets.size());
  for (const auto& tet : m.tets) {
    const double v =
        tet_volume(m.vertices[tet[0]], m.vertices[tet[1]], m.vertices[tet[2]], m.vertices[tet[3]]);
    m.tet_volumes.push_back(v);
    for (Index c : tet) m.lumped_volume[c] += 0.25 * v;
  }
  m.edges = unique_edges(m.tets, static_cast<Index>(m.vertices.size()));
  m.surface = std::move(surface);
  for (auto& p : m.surface.vertices) p *= o.scale;
  clock.lap(&MeshTimings::finish);
  return m;
}

void embed_surface(const TetMesh& m, const Eigen::Ref<const Eigen::VectorXd>& x,
                   Eigen::Ref<Eigen::VectorXd> out) {
  for (std::size_t s = 0; s < m.embedding.size(); ++s) {
    const SurfaceEmbedding& e = m.embedding[s];
    const auto& tet = m.tets[e.tet];
    Vector3d p = Vector3d::Zero();
    for (int c = 0; c < 4; ++c) p += e.weights[c] * x.segment<3>(3 * tet[c]);
    out.segment<3>(3 * static_cast<Index>(s)) = p;
  }
}

Eigen::VectorXd vertex_positions(const TetMesh& m) {
  Eigen::VectorXd x(3 * static_cast<Index>(m.vertices.size()));
  for (std::size_t v = 0; v < m.vertices.size(); ++v)
    x.segment<3>(3 * static_cast<Index>(v)) = m.vertices[v];
  return x;
}

std::vector<TetQuality> tet_qualities(const TetMesh& m) {
  std::vector<TetQuality> q;
  q.reserve(m.tets.size());
  for (const auto& tet : m.tets) q.push_back(quality_of(m.vertices, tet));
  return q;
}

MeshFacts mesh_facts(const TetMesh& m, double density) {
  MeshFacts f;
  f.vertices = static_cast<Index>(m.vertices.size());
  f.tets = static_cast<Index>(m.tets.size());
  f.springs = static_cast<Index>(m.edges.size());
  f.surface_vertices = static_cast<Index>(m.surface.vertices.size());
  f.surface_triangles = static_cast<Index>(m.surface.triangles.size());
  for (double v : m.tet_volumes) f.volume += v;
  f.enclosed_volume = enclosed_volume(m.surface);
  f.density = density;
  f.mass = density * f.volume;
  f.min_tet_volume = HUGE_VAL;
  f.min_dihedral_deg = HUGE_VAL;
  f.min_radius_ratio = HUGE_VAL;
  for (const TetQuality& q : tet_qualities(m)) {
    f.min_tet_volume = std::min(f.min_tet_volume, q.volume);
    f.min_dihedral_deg = std::min(f.min_dihedral_deg, q.min_dihedral * 180.0 / std::numbers::pi);
    f.max_aspect = std::max(f.max_aspect, q.aspect);
    f.min_radius_ratio = std::min(f.min_radius_ratio, q.radius_ratio);
  }
  f.barycentric_min = HUGE_VAL;
  f.barycentric_max = -HUGE_VAL;
  for (const SurfaceEmbedding& e : m.embedding) {
    if (e.tet < 0) continue;
    double sum = 0, lowest = HUGE_VAL;
    for (double w : e.weights) {
      f.barycentric_min = std::min(f.barycentric_min, w);
      f.barycentric_max = std::max(f.barycentric_max, w);
      sum += w;
      lowest = std::min(lowest, w);
    }
    f.embedded_surface_vertices += lowest >= -1e-12 && std::abs(sum - 1.0) <= 1e-12;
  }
  f.seconds = m.seconds.total();
  return f;
}

}  // namespace odestudy::mesh
