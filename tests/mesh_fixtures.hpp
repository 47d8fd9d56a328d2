// Surfaces for the mesher's tests: the faults a user's file can have, each made on purpose
// from a built-in shape, and a temporary folder for the files.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "odestudy/mesh/shapes.hpp"
#include "odestudy/mesh/surface.hpp"

namespace odestudy::testing {

namespace fs = std::filesystem;
using mesh::TriangleMesh;

// A folder of its own for one test, removed with everything in it.
class TempDir {
 public:
  explicit TempDir(const std::string& tag)
      : path_(fs::temp_directory_path() /
              ("odestudy_mesh_" + tag + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

// The box [lo, hi] with 2 triangles a face (12 in all), outward.
inline TriangleMesh box_between(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  TriangleMesh s = mesh::box_surface(0.5 * (hi - lo), 1e9);  // one cell a face
  for (auto& p : s.vertices) p += 0.5 * (hi + lo);
  return s;
}

// Both surfaces in one, vertices at identical coordinates merged (as a file would share them).
inline TriangleMesh merged(const TriangleMesh& a, const TriangleMesh& b) {
  TriangleMesh s;
  std::map<std::array<double, 3>, Eigen::Index> index_of;
  for (const TriangleMesh* part : {&a, &b}) {
    for (const auto& t : part->triangles) {
      std::array<Eigen::Index, 3> tri;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d& p = part->vertices[t[k]];
        auto [it, inserted] = index_of.emplace(std::array<double, 3>{p.x(), p.y(), p.z()},
                                               static_cast<Eigen::Index>(s.vertices.size()));
        if (inserted) s.vertices.push_back(p);
        tri[k] = it->second;
      }
      s.triangles.push_back(tri);
    }
  }
  return s;
}

// The unit cube with its last triangle removed: 3 boundary edges.
inline TriangleMesh open_box() {
  TriangleMesh s = box_between(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
  s.triangles.pop_back();
  return s;
}

// The unit cube with one triangle turned over: 3 edges traversed twice in one direction.
inline TriangleMesh flipped_box() {
  TriangleMesh s = box_between(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
  std::swap(s.triangles[5][1], s.triangles[5][2]);
  return s;
}

// Two cubes that overlap in [0.5, 1]^3: closed and oriented, but intersecting.
inline TriangleMesh overlapping_boxes() {
  return merged(box_between(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()),
                box_between(Eigen::Vector3d::Constant(0.5), Eigen::Vector3d::Constant(1.5)));
}

// Two cubes sharing the edge x = y = 1: that edge lies in four triangles.
inline TriangleMesh boxes_sharing_an_edge() {
  return merged(box_between(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()),
                box_between(Eigen::Vector3d(1, 1, 0), Eigen::Vector3d(2, 2, 1)));
}

// Two cubes touching at the corner (1, 1, 1): every edge is fine, the vertex is not.
inline TriangleMesh boxes_sharing_a_corner() {
  return merged(box_between(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()),
                box_between(Eigen::Vector3d::Ones(), Eigen::Vector3d::Constant(2)));
}

template <class Writer>
std::string write_file(const std::string& path, const TriangleMesh& s, Writer writer) {
  std::ofstream out(path, std::ios::binary);
  writer(s, out);
  return path;
}

}  // namespace odestudy::testing
