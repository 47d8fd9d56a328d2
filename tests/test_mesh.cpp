// The mesher (mesh/): surfaces, Steiner points, the kept tet set, its volumes and masses, the
// anchoring of the surface, determinism, and the VTK output. Small meshes (a few thousand
// tets) only; the large ones are in bench/bench_mesh.cpp.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

#include "mesh_fixtures.hpp"
#include "odestudy/mesh/random.hpp"
#include "odestudy/mesh/steiner.hpp"
#include "odestudy/mesh/surface_io.hpp"
#include "odestudy/mesh/tet_mesh.hpp"
#include "odestudy/mesh/vtk.hpp"

namespace odestudy {
namespace {

using Eigen::Index;
using Eigen::Vector3d;
using mesh::TetMesh;
using mesh::TriangleMesh;
constexpr double eps = std::numeric_limits<double>::epsilon();

mesh::MeshOptions small_options(const std::string& shape) {
  mesh::MeshOptions o;
  o.shape = shape;
  o.spacing = 0.25;
  return o;
}

const std::vector<std::string> kShapes = {"sphere", "box", "torus"};

// What f's MeshInputError says, checking that it blames `parameter` when one is named.
std::string error_of(const std::function<void()>& f, const std::string& parameter = "") {
  try {
    f();
  } catch (const mesh::MeshInputError& e) {
    if (!parameter.empty()) {
      EXPECT_EQ(e.parameter(), parameter) << e.what();
    }
    return e.detail();
  }
  return "(no error)";
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// The round-off of enclosed_volume: each triple product within 4 eps |a||b||c|, the sum of n
// terms within n eps of the sum of their magnitudes.
double volume_roundoff(const TriangleMesh& s) {
  double magnitude = 0;
  for (const auto& t : s.triangles)
    magnitude += s.vertices[t[0]].norm() * s.vertices[t[1]].norm() * s.vertices[t[2]].norm() / 6;
  return (static_cast<double>(s.triangles.size()) + 4) * eps * magnitude;
}

// --- random numbers, shapes, surfaces -----------------------------------------------------

TEST(MeshRandom, SplitMix64MatchesTheReferenceStream) {
  // The published test vector of the reference implementation, seed 1234567.
  const std::uint64_t expected[5] = {6457827717110365317ULL, 3203168211198807973ULL,
                                     9817491932198370423ULL, 4593380528125082431ULL,
                                     16408922859458223821ULL};
  mesh::SplitMix64 rng(1234567);
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(rng.next(), expected[k]);
    EXPECT_EQ(mesh::SplitMix64::at(1234567, static_cast<std::uint64_t>(k)), expected[k]);
  }
  EXPECT_EQ(mesh::SplitMix64::unit(0), 0.0);
  EXPECT_EQ(mesh::SplitMix64::unit(~std::uint64_t{0}), 1.0 - 0x1.0p-53);
}

TEST(MeshShapes, BuiltinsAreClosedOrientedSurfacesOfTheRightTopology) {
  for (const std::string& name : kShapes) {
    for (double spacing : {0.5, 0.2}) {
      const TriangleMesh s = mesh::builtin_shape(name, spacing).surface;
      EXPECT_GT(mesh::enclosed_volume(s), 0.0) << name << ": outward as generated";
      const TriangleMesh c = mesh::checked_surface(s, "shape", name);
      EXPECT_EQ(c.vertices.size(), s.vertices.size());
      EXPECT_EQ(mesh::enclosed_volume(c), mesh::enclosed_volume(s)) << "kept as it was";
      // Euler characteristic V - E + F (E = 3F/2 on a closed surface): 2, or 0 for the torus.
      const auto v = static_cast<long>(s.vertices.size()),
                 f = static_cast<long>(s.triangles.size());
      EXPECT_EQ(v - 3 * f / 2 + f, name == "torus" ? 0 : 2) << name;
    }
  }
  const TriangleMesh sphere = mesh::sphere_surface(1.0, 0.2);  // frequency ceil(1.0515/0.2) = 6
  EXPECT_EQ(sphere.vertices.size(), 10u * 36 + 2);
  for (const auto& p : sphere.vertices) EXPECT_NEAR(p.norm(), 1.0, 4 * eps);
}

// The inscribed polyhedra approach the smooth volumes as O(h^2); the box is exact.
TEST(MeshShapes, EnclosedVolumesConvergeAtSecondOrder) {
  for (const std::string& name : {std::string("sphere"), std::string("torus")}) {
    std::vector<double> log_h, log_e;
    for (double h : {0.4, 0.2, 0.1, 0.05}) {
      const mesh::BuiltinShape b = mesh::builtin_shape(name, h);
      const double error = b.exact_volume - mesh::enclosed_volume(b.surface);
      EXPECT_GT(error, 0.0) << name << " inscribed, h = " << h;
      log_h.push_back(std::log(h));
      log_e.push_back(std::log(error));
    }
    const double slope = (log_e.back() - log_e.front()) / (log_h.back() - log_h.front());
    EXPECT_NEAR(slope, 2.0, 0.15) << name;
  }
  const mesh::BuiltinShape box = mesh::builtin_shape("box", 0.3);
  EXPECT_NEAR(mesh::enclosed_volume(box.surface), box.exact_volume, volume_roundoff(box.surface));
}

TEST(MeshSurface, TopologyFaultsAreNamed) {
  using namespace odestudy::testing;
  auto check = [](const TriangleMesh& s) {
    return error_of([&] { mesh::checked_surface(s, "file", "x.off"); });
  };
  EXPECT_EQ(check(TriangleMesh{}), "empty: no triangles");
  EXPECT_TRUE(contains(check(open_box()), "not closed: 3 boundary edges (the first between"))
      << check(open_box());
  EXPECT_TRUE(contains(check(flipped_box()), "not consistently oriented: 3 edges are traversed"))
      << check(flipped_box());
  EXPECT_TRUE(contains(check(boxes_sharing_an_edge()),
                       "not a 2-manifold: 1 edge in more than two triangles"))
      << check(boxes_sharing_an_edge());
  EXPECT_TRUE(contains(check(boxes_sharing_a_corner()), "joins 2 separate fans"))
      << check(boxes_sharing_a_corner());
  EXPECT_TRUE(contains(check(overlapping_boxes()), "self-intersecting: "))
      << check(overlapping_boxes());
  TriangleMesh repeated = box_between(Vector3d::Zero(), Vector3d::Ones());
  repeated.triangles[0][1] = repeated.triangles[0][0];
  EXPECT_TRUE(contains(check(repeated), "degenerate: triangle 0 repeats vertex"))
      << check(repeated);
  TriangleMesh outside = box_between(Vector3d::Zero(), Vector3d::Ones());
  outside.triangles[2][2] = 99;
  EXPECT_EQ(check(outside), "triangle 2 refers to vertex 99, but there are 8 vertices");
}

TEST(MeshSurface, OrientationIsNormalizedToAPositiveVolume) {
  // Inside out: every triangle reversed.
  TriangleMesh s = mesh::sphere_surface(1.0, 0.3);
  const double v = mesh::enclosed_volume(s);
  for (auto& t : s.triangles) std::swap(t[1], t[2]);
  ASSERT_LT(mesh::enclosed_volume(s), 0.0);
  EXPECT_NEAR(mesh::enclosed_volume(mesh::checked_surface(s, "shape", "sphere")), v,
              2 * volume_roundoff(s));
  // A hollow ball: both shells generated outward; the cavity must turn inward.
  TriangleMesh inner = mesh::sphere_surface(0.5, 0.3);
  const double v_inner = mesh::enclosed_volume(inner);
  const TriangleMesh hollow = odestudy::testing::merged(mesh::sphere_surface(1.0, 0.3), inner);
  EXPECT_NEAR(mesh::enclosed_volume(mesh::checked_surface(hollow, "shape", "hollow")), v - v_inner,
              2 * volume_roundoff(hollow));
}

TEST(MeshSurface, FilesRoundTripInEveryFormat) {
  odestudy::testing::TempDir dir("roundtrip");
  const TriangleMesh torus = mesh::checked_surface(mesh::torus_surface(1.0, 0.4, 0.3), "", "");
  const double v = mesh::enclosed_volume(torus);
  struct Case {
    std::string name;
    void (*write)(const TriangleMesh&, std::ostream&);
    double tolerance;  // relative, of the volume: 0 for text, float rounding for binary STL
  };
  // ASCII formats carry the shortest round-trip decimal form of each double: exact. Binary
  // STL stores floats: each coordinate within 2^-24 relative, the volume within 3 times that.
  for (const Case& c : {Case{"t.off", mesh::write_off, 0}, Case{"t.obj", mesh::write_obj, 0},
                        Case{"t.stl", mesh::write_stl_ascii, 0},
                        Case{"b.stl", mesh::write_stl_binary, 3 * 0x1.0p-24}}) {
    const std::string path = odestudy::testing::write_file(dir.file(c.name), torus, c.write);
    const TriangleMesh back = mesh::read_surface(path);
    EXPECT_EQ(back.vertices.size(), torus.vertices.size()) << c.name;
    EXPECT_EQ(back.triangles.size(), torus.triangles.size()) << c.name;
    EXPECT_NEAR(mesh::enclosed_volume(back), v, c.tolerance * v + 2 * volume_roundoff(torus))
        << c.name;
  }
  // OFF and OBJ keep the vertex order: the same surface, bit for bit.
  const TriangleMesh off = mesh::read_surface(dir.file("t.off"));
  EXPECT_TRUE(off.vertices == torus.vertices);
  EXPECT_TRUE(off.triangles == torus.triangles);
  // Polygons are split into fans: the cube as six quads.
  {
    std::ofstream quads(dir.file("quads.off"));
    quads << "OFF\n8 6 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
             "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";
  }
  const TriangleMesh cube = mesh::read_surface(dir.file("quads.off"));
  EXPECT_EQ(cube.triangles.size(), 12u);
  EXPECT_NEAR(mesh::enclosed_volume(cube), 1.0, volume_roundoff(cube));
}

TEST(MeshSurface, QueriesClassifyPointsAndMeasureDistance) {
  const TriangleMesh box = mesh::checked_surface(mesh::box_surface({1, 0.5, 0.5}, 0.3), "", "");
  const mesh::SurfaceQuery q(box);
  EXPECT_EQ(q.side({0, 0, 0}), mesh::Side::inside);
  EXPECT_EQ(q.side({0.99, 0.49, -0.49}), mesh::Side::inside);
  EXPECT_EQ(q.side({1.0, 0.1, 0.2}), mesh::Side::on_surface);
  EXPECT_EQ(q.side({1.01, 0, 0}), mesh::Side::outside);
  EXPECT_NEAR(q.squared_distance({0, 0, 0}), 0.25, 4 * eps);
  EXPECT_NEAR(q.squared_distance({2, 0, 0}), 1.0, 8 * eps);
  EXPECT_NEAR(q.squared_distance({2, 1.5, 0}), 2.0, 16 * eps);
}

// --- tet quality --------------------------------------------------------------------------

TEST(MeshQuality, RegularTetAndDegenerateShapes) {
  // The regular tet of edge 2 sqrt 2: alternate corners of the cube [-1, 1]^3.
  const Vector3d a(1, 1, 1), b(1, -1, -1), c(-1, 1, -1), d(-1, -1, 1);
  const double det = (b - a).dot((c - a).cross(d - a));
  const auto [p, q, r, s] = det > 0 ? std::array{a, b, c, d} : std::array{a, c, b, d};
  const mesh::TetQuality regular = mesh::tet_quality(p, q, r, s);
  EXPECT_NEAR(regular.volume, 8.0 / 3.0, 8 * eps);  // a^3 / (6 sqrt 2), a = 2 sqrt 2
  EXPECT_NEAR(regular.radius_ratio, 1.0, 8 * eps);
  EXPECT_NEAR(regular.aspect, 1.0, 8 * eps);
  EXPECT_NEAR(regular.min_dihedral, std::acos(1.0 / 3.0), 8 * eps);
  // A sliver: a unit square's corners with two opposite ones lifted by 1e-3.
  const mesh::TetQuality sliver =
      mesh::tet_quality({0, 0, 0}, {1, 0, 1e-3}, {1, 1, 0}, {0, 1, 1e-3});
  const mesh::TetQuality sliver_r =
      sliver.volume > 0 ? sliver
                        : mesh::tet_quality({0, 0, 0}, {1, 1, 0}, {1, 0, 1e-3}, {0, 1, 1e-3});
  EXPECT_GT(sliver_r.volume, 0.0);
  EXPECT_LT(sliver_r.radius_ratio, 1e-2);
  EXPECT_LT(sliver_r.min_dihedral, 1e-2);
  EXPECT_GT(sliver_r.aspect, 100.0);
  // Inverted: no shape.
  const mesh::TetQuality inverted = mesh::tet_quality(p, r, q, s);
  EXPECT_LT(inverted.volume, 0.0);
  EXPECT_EQ(inverted.radius_ratio, 0.0);
  EXPECT_TRUE(std::isinf(inverted.aspect));
  // Barycentric coordinates: the corners and the centroid.
  const auto w = mesh::barycentric(0.25 * (p + q + r + s), p, q, r, s);
  for (double x : w) EXPECT_NEAR(x, 0.25, 4 * eps);
  const auto wq = mesh::barycentric(q, p, q, r, s);
  EXPECT_NEAR(wq[1], 1.0, 4 * eps);
  EXPECT_NEAR(wq[0] + wq[2] + wq[3], 0.0, 4 * eps);
}

// --- the tet mesh -------------------------------------------------------------------------

// The faces of the kept tets that no other kept tet shares, outward: for a positive tet
// (a, b, c, d) the outward faces are (a, c, b), (a, b, d), (a, d, c), (b, c, d).
std::vector<std::array<Index, 3>> boundary_faces(const TetMesh& m) {
  std::map<std::array<Index, 3>, std::pair<int, std::array<Index, 3>>> faces;
  for (const auto& t : m.tets) {
    for (const std::array<Index, 3>& f :
         {std::array{t[0], t[2], t[1]}, std::array{t[0], t[1], t[3]}, std::array{t[0], t[3], t[2]},
          std::array{t[1], t[2], t[3]}}) {
      std::array<Index, 3> key = f;
      std::sort(key.begin(), key.end());
      auto& entry = faces[key];
      ++entry.first;
      entry.second = f;
    }
  }
  std::vector<std::array<Index, 3>> out;
  for (const auto& [key, entry] : faces) {
    EXPECT_LE(entry.first, 2) << "a face in more than two tets";
    if (entry.first == 1) out.push_back(entry.second);
  }
  return out;
}

std::vector<std::vector<Index>> tets_of_vertices(const TetMesh& m) {
  std::vector<std::vector<Index>> of(m.vertices.size());
  for (std::size_t k = 0; k < m.tets.size(); ++k)
    for (Index v : m.tets[k]) of[v].push_back(static_cast<Index>(k));
  return of;
}

class MeshShape : public ::testing::TestWithParam<std::string> {
 protected:
  static const TetMesh& mesh_of(const std::string& shape) {
    static std::map<std::string, TetMesh> cache;
    auto it = cache.find(shape);
    if (it == cache.end())
      it = cache.emplace(shape, mesh::build_tet_mesh(small_options(shape))).first;
    return it->second;
  }
  const TetMesh& m() const { return mesh_of(GetParam()); }
};

// Sum of tet volumes against the divergence theorem over the boundary of the kept set:
// V = (1/6) sum over boundary faces of p . (q x r). Round-off: each triple product is within
// 4 eps |p||q||r| and each sum of n terms within n eps of the sum of magnitudes.
TEST_P(MeshShape, TetVolumesSumToTheVolumeBoundedByTheKeptSet) {
  const auto faces = boundary_faces(m());
  double flux = 0, magnitude = 0;
  for (const auto& f : faces) {
    const Vector3d &p = m().vertices[f[0]], &q = m().vertices[f[1]], &r = m().vertices[f[2]];
    flux += p.dot(q.cross(r)) / 6;
    magnitude += p.norm() * q.norm() * r.norm() / 6;
  }
  double sum = 0;
  for (double v : m().tet_volumes) sum += v;
  const double n = static_cast<double>(faces.size() + m().tets.size());
  EXPECT_NEAR(sum, flux, (n + 8) * eps * (magnitude + sum)) << GetParam();
  const double smallest = *std::min_element(m().tet_volumes.begin(), m().tet_volumes.end());
  EXPECT_LT((n + 8) * eps * (magnitude + sum), 1e-3 * smallest) << "the test sees one tet";
  const mesh::MeshFacts f = mesh::mesh_facts(m(), 1000.0);
  EXPECT_EQ(f.volume, sum);
  // The body is the surface grown by the layer: more than the enclosed volume.
  EXPECT_GT(f.volume, f.enclosed_volume);
}

TEST_P(MeshShape, MassIsDensityTimesVolumeAndLumpedVolumesAddUp) {
  const double density = 1234.5;
  const mesh::MeshFacts f = mesh::mesh_facts(m(), density);
  EXPECT_EQ(f.mass, density * f.volume);
  double lumped = 0;
  for (double v : m().lumped_volume) {
    EXPECT_GT(v, 0.0);
    lumped += v;
  }
  const double n = static_cast<double>(m().tets.size() + m().vertices.size());
  EXPECT_NEAR(density * lumped, f.mass, 4 * n * eps * f.mass);
  // Each vertex carries a quarter of each incident tet.
  const auto of = tets_of_vertices(m());
  for (std::size_t v = 0; v < m().vertices.size(); ++v) {
    double expected = 0;
    for (Index k : of[v]) expected += m().tet_volumes[k] / 4;
    EXPECT_NEAR(m().lumped_volume[v], expected, 8 * eps * expected);
  }
}

TEST_P(MeshShape, TetsArePositiveEdgesUniqueAndNoVertexIsolated) {
  std::set<std::array<Index, 2>> edges;
  for (std::size_t k = 0; k < m().tets.size(); ++k) {
    const auto& t = m().tets[k];
    const double v = mesh::tet_volume(m().vertices[t[0]], m().vertices[t[1]], m().vertices[t[2]],
                                      m().vertices[t[3]]);
    EXPECT_GT(v, 0.0);
    EXPECT_EQ(v, m().tet_volumes[k]);
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) edges.insert({std::min(t[a], t[b]), std::max(t[a], t[b])});
  }
  EXPECT_GT(mesh::mesh_facts(m(), 1).min_tet_volume, 0.0);
  const std::vector<std::array<Index, 2>> expected(edges.begin(), edges.end());
  EXPECT_TRUE(expected == m().edges);
  const auto of = tets_of_vertices(m());
  for (const auto& list : of) EXPECT_FALSE(list.empty());
  EXPECT_EQ(m().vertex_in_layer.size(), m().vertices.size());
}

// Every surface vertex in a tet of the mesh with weights >= -1e-12 summing to 1 within 1e-12,
// reproducing it: |sum w_i x_i - x_s| within the round-off of the weighted sum and of the
// weights themselves (Cramer's rule: ~ 8 eps over the tet's radius ratio, times its size).
TEST_P(MeshShape, EverySurfaceVertexIsEmbedded) {
  const TetMesh& mesh = m();
  ASSERT_EQ(mesh.embedding.size(), mesh.surface.vertices.size());
  Eigen::VectorXd xs(3 * static_cast<Index>(mesh.embedding.size()));
  mesh::embed_surface(mesh, mesh::vertex_positions(mesh), xs);
  const auto q = mesh::tet_qualities(mesh);
  for (std::size_t s = 0; s < mesh.embedding.size(); ++s) {
    const auto& e = mesh.embedding[s];
    ASSERT_GE(e.tet, 0);
    ASSERT_LT(e.tet, static_cast<Index>(mesh.tets.size()));
    double sum = 0;
    for (double w : e.weights) {
      EXPECT_GE(w, -1e-12);
      sum += w;
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    const auto& t = mesh.tets[e.tet];
    double size = 0;
    for (Index v : t) size = std::max(size, (mesh.vertices[v] - mesh.surface.vertices[s]).norm());
    const double bound =
        64 * eps * (mesh.surface.vertices[s].norm() + size / q[e.tet].radius_ratio);
    EXPECT_LE((xs.segment<3>(3 * static_cast<Index>(s)) - mesh.surface.vertices[s]).norm(), bound);
  }
  const mesh::MeshFacts f = mesh::mesh_facts(mesh, 1);
  EXPECT_EQ(f.embedded_surface_vertices, f.surface_vertices);
  EXPECT_GE(f.barycentric_min, -1e-12);
  EXPECT_LE(f.barycentric_max, 1.0 + 1e-12);
}

// x -> A x + b on the tet vertices moves the embedded surface by the same map: sum w_i (A x_i
// + b) = A sum w_i x_i + b because sum w_i = 1 (w_a = 1 - w_b - w_c - w_d: to one rounding).
TEST_P(MeshShape, AnAffineMapOfTheTetsMovesTheSurfaceByTheSameMap) {
  const TetMesh& mesh = m();
  Eigen::Matrix3d A;
  A << 1.3, -0.4, 0.2, 0.5, 0.9, -0.7, 0.1, 0.3, 1.6;
  const Vector3d b(0.7, -2.1, 3.3);
  const Eigen::VectorXd x = mesh::vertex_positions(mesh);
  Eigen::VectorXd y(x.size());
  for (Index v = 0; v < x.size() / 3; ++v) y.segment<3>(3 * v) = A * x.segment<3>(3 * v) + b;
  const Index ns = static_cast<Index>(mesh.embedding.size());
  Eigen::VectorXd xs(3 * ns), ys(3 * ns);
  mesh::embed_surface(mesh, x, xs);
  mesh::embed_surface(mesh, y, ys);
  for (Index s = 0; s < ns; ++s) {
    const auto& e = mesh.embedding[static_cast<std::size_t>(s)];
    double w_abs = 0, x_max = 0;
    for (int c = 0; c < 4; ++c) {
      w_abs += std::abs(e.weights[c]);
      x_max = std::max(x_max, mesh.vertices[mesh.tets[e.tet][c]].norm());
    }
    // Each of the sums above rounds within a few eps of the magnitudes it adds.
    const double bound = 16 * eps * w_abs * (A.norm() * x_max + b.norm());
    EXPECT_LE((ys.segment<3>(3 * s) - (A * xs.segment<3>(3 * s) + b)).norm(), bound) << s;
  }
}

// Step 4: a tet is kept when its centroid is within the layer L of the surface (the sphere's
// polyhedron is inscribed in the unit sphere, so |c| <= 1 + L), or when it anchors a vertex.
TEST(MeshSelection, KeptTetsLieInTheGrownSurfaceOrAnchorIt) {
  const mesh::MeshOptions o = small_options("sphere");
  const TetMesh m = mesh::build_tet_mesh(o);
  std::set<Index> anchors;
  for (const auto& e : m.embedding) anchors.insert(e.tet);
  const double grown = 1.0 + o.layer * o.spacing;
  Index outside = 0;
  for (std::size_t k = 0; k < m.tets.size(); ++k) {
    const auto& t = m.tets[k];
    const Vector3d c =
        0.25 * (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]] + m.vertices[t[3]]);
    if (c.norm() > grown + 1e-12) {
      ++outside;
      EXPECT_TRUE(anchors.count(static_cast<Index>(k))) << "tet " << k << " at |c| = " << c.norm();
    }
  }
  EXPECT_LE(outside, m.stats.kept_for_surface);
  // The torus' hole is spanned by Delaunay tets whose centroids are far from the surface.
  EXPECT_GT(mesh::build_tet_mesh(small_options("torus")).stats.dropped_outside, 0);
  EXPECT_EQ(static_cast<Index>(m.tets.size()), m.stats.delaunay_tets - m.stats.dropped_outside +
                                                   m.stats.kept_for_surface -
                                                   m.stats.dropped_slivers - m.stats.dropped_flat);
}

// Step 6: no tet on the boundary of the kept set is below the radius-ratio threshold unless
// it anchors a surface vertex; with the threshold 0 nothing is peeled.
TEST_P(MeshShape, NoSliverOnTheBoundaryButAnchors) {
  const TetMesh& mesh = m();
  const double threshold = small_options(GetParam()).min_radius_ratio;
  std::set<Index> anchors;
  for (const auto& e : mesh.embedding) anchors.insert(e.tet);
  std::map<std::array<Index, 3>, int> face_count;
  auto faces_of = [](const std::array<Index, 4>& t) {
    std::vector<std::array<Index, 3>> f = {
        {t[1], t[2], t[3]}, {t[0], t[2], t[3]}, {t[0], t[1], t[3]}, {t[0], t[1], t[2]}};
    for (auto& x : f) std::sort(x.begin(), x.end());
    return f;
  };
  for (const auto& t : mesh.tets)
    for (const auto& f : faces_of(t)) ++face_count[f];
  const auto q = mesh::tet_qualities(mesh);
  Index boundary_tets = 0;
  for (std::size_t k = 0; k < mesh.tets.size(); ++k) {
    bool on_boundary = false;
    for (const auto& f : faces_of(mesh.tets[k])) on_boundary |= face_count[f] == 1;
    if (!on_boundary) continue;
    ++boundary_tets;
    if (!anchors.count(static_cast<Index>(k))) {
      EXPECT_GE(q[k].radius_ratio, threshold) << k;
    }
  }
  EXPECT_GT(boundary_tets, 0);
  EXPECT_GT(mesh.stats.dropped_slivers, 0) << "the default threshold peels something";
  mesh::MeshOptions none = small_options(GetParam());
  none.min_radius_ratio = 0;
  EXPECT_EQ(mesh::build_tet_mesh(none).stats.dropped_slivers, 0);
}

INSTANTIATE_TEST_SUITE_P(Shapes, MeshShape, ::testing::ValuesIn(kShapes),
                         [](const auto& info) { return info.param; });

bool same_mesh(const TetMesh& a, const TetMesh& b) {
  if (a.vertices != b.vertices || a.tets != b.tets || a.edges != b.edges) return false;
  if (a.tet_volumes != b.tet_volumes || a.lumped_volume != b.lumped_volume) return false;
  if (a.embedding.size() != b.embedding.size()) return false;
  for (std::size_t s = 0; s < a.embedding.size(); ++s)
    if (a.embedding[s].tet != b.embedding[s].tet ||
        a.embedding[s].weights != b.embedding[s].weights)
      return false;
  return true;
}

TEST(MeshDeterminism, TheSameSeedGivesTheSameMeshBitForBit) {
  mesh::MeshOptions o = small_options("torus");
  const TetMesh a = mesh::build_tet_mesh(o), b = mesh::build_tet_mesh(o);
  EXPECT_TRUE(same_mesh(a, b));
  o.seed = 2;
  const TetMesh c = mesh::build_tet_mesh(o);
  EXPECT_FALSE(same_mesh(a, c));
  EXPECT_NE(a.vertices[0], c.vertices[0]);
  // Without jitter the seed does not matter: the grid itself.
  o.jitter = 0;
  const TetMesh g1 = mesh::build_tet_mesh(o);
  o.seed = 7;
  EXPECT_TRUE(same_mesh(g1, mesh::build_tet_mesh(o)));
}

TEST(MeshScale, ScaleMultipliesPositionsAndVolumes) {
  mesh::MeshOptions o = small_options("box");
  const TetMesh unit = mesh::build_tet_mesh(o);
  o.scale = 0.01;
  const TetMesh small = mesh::build_tet_mesh(o);
  ASSERT_EQ(small.tets, unit.tets);
  const mesh::MeshFacts fu = mesh::mesh_facts(unit, 1), fs = mesh::mesh_facts(small, 1);
  EXPECT_NEAR(fs.volume, 1e-6 * fu.volume, 1e-12 * fs.volume);
  EXPECT_NEAR(fs.enclosed_volume, 1e-6 * 2.0, 1e-12 * fs.enclosed_volume);
  EXPECT_NEAR(fs.min_dihedral_deg, fu.min_dihedral_deg, 1e-9);
}

// A layer of one spacing does not always wrap a sharp tip: on the regular tetrahedron at
// spacing 0.3 with seed 1 a corner lies outside the points' hull. The nodes added around it
// cover it; with no layer at all, every vertex of the sphere is covered that way.
TEST(MeshCover, TipsOutsideThePointsHullAreCovered) {
  TriangleMesh tet;
  tet.vertices = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  tet.triangles = {{0, 1, 2}, {0, 3, 1}, {0, 2, 3}, {1, 3, 2}};
  tet = mesh::checked_surface(tet, "file", "tet.off");
  mesh::MeshOptions o = small_options("mesh");
  o.spacing = 0.3;
  o.seed = 1;
  const TetMesh m = mesh::build_tet_mesh(tet, o);
  EXPECT_GT(m.stats.added_for_surface, 0);
  EXPECT_EQ(mesh::mesh_facts(m, 1).embedded_surface_vertices, 4);
  o.cover_surface = false;
  EXPECT_TRUE(contains(error_of([&] { mesh::build_tet_mesh(tet, o); }), "lies in no tet"));

  mesh::MeshOptions bare = small_options("sphere");
  bare.layer = 0;
  const TetMesh b = mesh::build_tet_mesh(bare);
  EXPECT_EQ(b.stats.steiner_layer, 0);
  EXPECT_GT(b.stats.added_for_surface, 0);
  const mesh::MeshFacts f = mesh::mesh_facts(b, 1);
  EXPECT_EQ(f.embedded_surface_vertices, f.surface_vertices);
}

TEST(MeshErrors, InputsTheMesherCannotMeshAreNamed) {
  mesh::MeshOptions o = small_options("sphere");
  o.layer = 0;  // every surface vertex outside the points' hull
  o.cover_surface = false;
  EXPECT_TRUE(error_of([&] { mesh::build_tet_mesh(o); }, "layer").starts_with("surface vertex 0"));
  o = small_options("sphere");
  o.spacing = 1e-3;  // 8e9 nodes
  const std::string too_fine = error_of([&] { mesh::build_tet_mesh(o); }, "spacing");
  EXPECT_TRUE(contains(too_fine, "more than max_grid_nodes = 2000000")) << too_fine;
  // The spacing it suggests fits, with the margin that grows with it.
  const double suggested = std::stod(too_fine.substr(too_fine.find("spacing >= ") + 11));
  const mesh::Box3 box{-Vector3d::Ones(), Vector3d::Ones()};
  const double margin = std::max(1.0, mesh::cover_radius(1.0, 0.5)) + 1.0;  // max(L, R) + s
  EXPECT_NO_THROW(mesh::steiner_grid(box, suggested, margin * suggested, 0.5, 1, 2'000'000));
  EXPECT_THROW(
      mesh::steiner_grid(box, 0.98 * suggested, margin * 0.98 * suggested, 0.5, 1, 2'000'000),
      mesh::MeshInputError);
  Parameters p(mesh::mesh_parameter_specs());
  p.set("shape", "mesh");
  EXPECT_TRUE(contains(error_of([&] { mesh::mesh_options(p); }), "needs the surface"));
  p.set("shape", "box");
  p.set("file", "x.off");
  EXPECT_TRUE(contains(error_of([&] { mesh::mesh_options(p); }), "a file needs shape=mesh"));
}

TEST(MeshParameters, TextParametersHoldTheirText) {
  Parameters p(mesh::mesh_parameter_specs());
  EXPECT_EQ(p.string("file"), "");
  p.set("file", "/some/where/body.stl");
  EXPECT_EQ(p.string("file"), "/some/where/body.stl");
  EXPECT_EQ(p.text("file"), "/some/where/body.stl");
  EXPECT_THROW(p.set_value("file", 1.0), InvalidParameter);
  const mesh::MeshOptions o = [&] {
    p.set("shape", "mesh");
    return mesh::mesh_options(p);
  }();
  EXPECT_EQ(o.file, "/some/where/body.stl");
  for (const auto& s : mesh::mesh_parameter_specs()) EXPECT_FALSE(s.accepted().empty()) << s.name;
}

// --- VTK ----------------------------------------------------------------------------------

TEST(MeshVtk, LegacyFileReadsBackAsTheMesh) {
  const TetMesh m = mesh::build_tet_mesh(small_options("box"));
  std::stringstream legacy;
  mesh::write_vtk(m, mesh::VtkFormat::legacy, legacy);
  std::string word;
  std::size_t n = 0;
  while (legacy >> word && word != "POINTS") {
  }
  legacy >> n >> word;
  ASSERT_EQ(n, m.vertices.size());
  for (const auto& p : m.vertices) {
    Vector3d q;
    legacy >> q.x() >> q.y() >> q.z();
    EXPECT_EQ(q, p);  // shortest round-trip decimals: exact
  }
  std::size_t cells = 0, size = 0;
  legacy >> word >> cells >> size;
  EXPECT_EQ(word, "CELLS");
  ASSERT_EQ(cells, m.tets.size());
  EXPECT_EQ(size, 5 * cells);
  for (const auto& t : m.tets) {
    Index four, a, b, c, d;
    legacy >> four >> a >> b >> c >> d;
    EXPECT_EQ(four, 4);
    EXPECT_EQ((std::array<Index, 4>{a, b, c, d}), t);
  }
  const std::string rest = legacy.str();
  for (const char* field : {"SCALARS radius_ratio", "SCALARS min_dihedral_deg", "SCALARS aspect",
                            "POINT_DATA", "SCALARS lumped_volume"})
    EXPECT_TRUE(contains(rest, field)) << field;

  std::stringstream xml;
  mesh::write_vtk(m, mesh::VtkFormat::xml, xml);
  const std::string text = xml.str();
  EXPECT_TRUE(contains(text, fmt::format("NumberOfPoints=\"{}\" NumberOfCells=\"{}\"",
                                         m.vertices.size(), m.tets.size())));
  EXPECT_TRUE(contains(text, "Name=\"radius_ratio\""));
  EXPECT_TRUE(text.ends_with("</VTKFile>\n"));
  EXPECT_EQ(mesh::vtk_format_for("a/b.VTU"), mesh::VtkFormat::xml);
  EXPECT_EQ(mesh::vtk_format_for("b.vtk"), mesh::VtkFormat::legacy);
  EXPECT_FALSE(mesh::vtk_format_for("b.vtk.txt"));
  EXPECT_FALSE(mesh::vtk_format_for("dir.vtk/b"));
}

// The installed headers need none of CGAL's: only mesh/cgal/*.cpp include it.
TEST(MeshHeaders, NoInstalledHeaderIncludesCgal) {
  namespace fs = std::filesystem;
  Index headers = 0;
  for (const char* folder : {"problems", "integrators", "analysis", "mesh"}) {
    for (const auto& entry :
         fs::recursive_directory_iterator(fs::path(ODESTUDY_SOURCE_DIR) / folder)) {
      if (entry.path().extension() != ".hpp") continue;
      ++headers;
      std::ifstream in(entry.path());
      const std::string text((std::istreambuf_iterator<char>(in)), {});
      EXPECT_FALSE(contains(text, "#include <CGAL/")) << entry.path();
    }
  }
  EXPECT_GT(headers, 10);
}

}  // namespace
}  // namespace odestudy
