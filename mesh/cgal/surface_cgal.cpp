// The CGAL side of the surfaces (surface_io.hpp): reading, self-intersection, orientation and
// the inside / distance queries. One of the two translation units that include CGAL (with
// delaunay_cgal.cpp): CGAL is slow to compile and needs -frounding-math, which only these two
// get (CMakeLists.txt, odestudy_cgal).
#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/OBJ.h>
#include <CGAL/IO/OFF.h>
#include <CGAL/IO/STL.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "odestudy/mesh/surface_io.hpp"

namespace odestudy::mesh {

namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;
using Primitive = CGAL::AABB_face_graph_triangle_primitive<Mesh>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
using Index = Eigen::Index;

Mesh to_surface_mesh(const TriangleMesh& s) {
  std::vector<Point> points;
  points.reserve(s.vertices.size());
  for (const auto& p : s.vertices) points.emplace_back(p.x(), p.y(), p.z());
  std::vector<std::array<std::size_t, 3>> triangles;
  triangles.reserve(s.triangles.size());
  for (const auto& t : s.triangles)
    triangles.push_back({static_cast<std::size_t>(t[0]), static_cast<std::size_t>(t[1]),
                         static_cast<std::size_t>(t[2])});
  Mesh m;
  PMP::polygon_soup_to_polygon_mesh(points, triangles, m);
  return m;
}

// Each triangle of s as oriented in m: kept, or reversed (b and c swapped) where m turned its
// face. polygon_soup_to_polygon_mesh numbers vertices and faces in the soup's order; a face
// that does not match its triangle would be a broken assumption, not a user's error.
void take_orientation(const Mesh& m, TriangleMesh& s) {
  for (Mesh::Face_index f : m.faces()) {
    std::array<Index, 3> t{};
    int k = 0;
    for (Mesh::Vertex_index v : m.vertices_around_face(m.halfedge(f)))
      t[k++] = static_cast<Index>(v.idx());
    auto& tri = s.triangles.at(f.idx());
    auto rotation_of = [](const std::array<Index, 3>& a, const std::array<Index, 3>& b) {
      return a == b || a == std::array{b[1], b[2], b[0]} || a == std::array{b[2], b[0], b[1]};
    };
    if (rotation_of(t, tri)) continue;
    std::swap(tri[1], tri[2]);
    if (!rotation_of(t, tri))
      throw std::logic_error(
          fmt::format("checked_surface: face {} does not match its triangle", f.idx()));
  }
}

// CGAL's readers, when verbose, explain a failure on std::cerr (and the STL reader reports its
// progress on std::cout): both are caught, so that nothing reaches the user's terminal or the
// JSON on stdout, and the explanation goes into the error message.
class ReaderOutput {
 public:
  ReaderOutput()
      : saved_out_(std::cout.rdbuf(progress_.rdbuf())),
        saved_err_(std::cerr.rdbuf(errors_.rdbuf())) {}
  ~ReaderOutput() {
    std::cout.rdbuf(saved_out_);
    std::cerr.rdbuf(saved_err_);
  }
  ReaderOutput(const ReaderOutput&) = delete;
  ReaderOutput& operator=(const ReaderOutput&) = delete;
  // The last non-empty line written to std::cerr, without its end.
  std::string last_error() const {
    std::istringstream in(errors_.str());
    std::string line, last;
    while (std::getline(in, line))
      if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
    return last;
  }

 private:
  std::ostringstream progress_, errors_;
  std::streambuf* saved_out_;
  std::streambuf* saved_err_;
};

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

TriangleMesh read_surface(const std::string& path) {
  namespace fs = std::filesystem;
  auto fail = [&](std::string detail) { return MeshInputError("file", path, std::move(detail)); };
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) throw fail("no such file");
  if (fs::is_directory(status)) throw fail("is a directory, not a file");
  const std::string ext = lower(fs::path(path).extension().string());
  if (ext != ".off" && ext != ".obj" && ext != ".stl")
    throw fail(fmt::format("unknown format '{}'; accepted: .off, .obj, .stl",
                           ext.empty() ? "(no extension)" : ext));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw fail(fmt::format("cannot open: {}", std::strerror(errno)));
  if (in.peek() == std::ifstream::traits_type::eof()) throw fail("empty: the file has no data");

  std::vector<Point> points;
  std::vector<std::vector<std::size_t>> polygons;
  bool ok = false;
  std::string complaint;
  {
    ReaderOutput capture;
    const auto verbose = CGAL::parameters::verbose(true);
    if (ext == ".off") ok = CGAL::IO::read_OFF(in, points, polygons, verbose);
    if (ext == ".obj") ok = CGAL::IO::read_OBJ(in, points, polygons, verbose);
    if (ext == ".stl") ok = CGAL::IO::read_STL(in, points, polygons, verbose);
    complaint = capture.last_error();
  }
  const std::string format = lower(ext.substr(1));
  if (!ok)
    throw fail(fmt::format("unreadable as {}: {}", format,
                           complaint.empty() ? "the reader found no valid data" : complaint));

  TriangleMesh s;
  s.vertices.reserve(points.size());
  for (const Point& p : points) s.vertices.emplace_back(p.x(), p.y(), p.z());
  for (std::size_t f = 0; f < polygons.size(); ++f) {
    const auto& poly = polygons[f];
    if (poly.size() < 3)
      throw fail(fmt::format("face {} has {} corners; a face needs at least 3", f, poly.size()));
    for (std::size_t k = 1; k + 1 < poly.size(); ++k)
      s.triangles.push_back({static_cast<Index>(poly[0]), static_cast<Index>(poly[k]),
                             static_cast<Index>(poly[k + 1])});
  }
  return checked_surface(std::move(s), "file", path);
}

TriangleMesh checked_surface(TriangleMesh s, const std::string& parameter,
                             const std::string& value) {
  s = checked_topology(std::move(s), parameter, value);
  Mesh m = to_surface_mesh(s);
  if (PMP::does_self_intersect(m)) {
    std::vector<std::pair<Mesh::Face_index, Mesh::Face_index>> pairs;
    PMP::self_intersections(m, std::back_inserter(pairs));
    const auto [f, g] = pairs.front();
    throw MeshInputError(
        parameter, value,
        f == g ? fmt::format("degenerate: triangle {} has zero area", f.idx())
               : fmt::format("self-intersecting: {} pair{} of triangles intersect (the first: "
                             "triangles {} and {})",
                             pairs.size(), pairs.size() == 1 ? "" : "s", f.idx(), g.idx()));
  }
  PMP::orient_to_bound_a_volume(m);
  take_orientation(m, s);
  return s;
}

struct SurfaceQuery::Impl {
  explicit Impl(const TriangleMesh& s)
      : mesh(to_surface_mesh(s)), tree(faces(mesh).first, faces(mesh).second, mesh), side(tree) {
    tree.accelerate_distance_queries();
  }
  Mesh mesh;
  Tree tree;
  CGAL::Side_of_triangle_mesh<Mesh, K, CGAL::Default, Tree> side;
};

SurfaceQuery::SurfaceQuery(const TriangleMesh& s) : impl_(std::make_unique<Impl>(s)) {}
SurfaceQuery::~SurfaceQuery() = default;

Side SurfaceQuery::side(const Eigen::Vector3d& p) const {
  switch (impl_->side(Point(p.x(), p.y(), p.z()))) {
    case CGAL::ON_BOUNDED_SIDE:
      return Side::inside;
    case CGAL::ON_BOUNDARY:
      return Side::on_surface;
    default:
      return Side::outside;
  }
}

double SurfaceQuery::squared_distance(const Eigen::Vector3d& p) const {
  return impl_->tree.squared_distance(Point(p.x(), p.y(), p.z()));
}

}  // namespace odestudy::mesh
