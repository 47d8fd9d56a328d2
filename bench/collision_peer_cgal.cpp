// CGAL peer for bench_collision (collision_peers.hpp): the filtered kernel's tet-tet test and
// orientation, on points converted once.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/intersections.h>

#include "bench/collision_peers.hpp"

namespace odestudy::bench {

namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
Kernel::Point_3 point(const Vec3& p) {
  return {p.x(), p.y(), p.z()};
}
Kernel::Tetrahedron_3 tetrahedron(const Tet& t) {
  return {point(t[0]), point(t[1]), point(t[2]), point(t[3])};
}
}  // namespace

struct CgalTetPairs::Impl {
  std::vector<std::pair<Kernel::Tetrahedron_3, Kernel::Tetrahedron_3>> pairs;
};

CgalTetPairs::CgalTetPairs(std::span<const std::pair<Tet, Tet>> pairs)
    : impl_(std::make_unique<Impl>()) {
  impl_->pairs.reserve(pairs.size());
  for (const auto& [a, b] : pairs) impl_->pairs.emplace_back(tetrahedron(a), tetrahedron(b));
}

CgalTetPairs::~CgalTetPairs() = default;

std::size_t CgalTetPairs::count_intersecting() const {
  std::size_t n = 0;
  for (const auto& [a, b] : impl_->pairs) n += CGAL::do_intersect(a, b);
  return n;
}

long CgalTetPairs::orientation_sum(std::span<const Vec3> points) {
  std::vector<Kernel::Point_3> p;
  p.reserve(points.size());
  for (const Vec3& v : points) p.push_back(point(v));
  long sum = 0;
  for (std::size_t i = 0; i + 3 < p.size(); i += 4) {
    sum += static_cast<int>(CGAL::orientation(p[i], p[i + 1], p[i + 2], p[i + 3]));
  }
  return sum;
}

}  // namespace odestudy::bench
