#include "odestudy/mesh/tet_quality.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>

namespace odestudy::mesh {

using Eigen::Vector3d;

namespace {

double det3(const Vector3d& u, const Vector3d& v, const Vector3d& w) {
  return u.dot(v.cross(w));
}

}  // namespace

double tet_volume(const Vector3d& a, const Vector3d& b, const Vector3d& c, const Vector3d& d) {
  return det3(b - a, c - a, d - a) / 6.0;
}

TetQuality tet_quality(const Vector3d& a, const Vector3d& b, const Vector3d& c, const Vector3d& d) {
  TetQuality q;
  const Vector3d u = b - a, v = c - a, w = d - a;
  const double det = det3(u, v, w);
  q.volume = det / 6.0;
  if (!(det > 0.0)) {
    q.aspect = std::numeric_limits<double>::infinity();
    return q;
  }
  const std::array<const Vector3d*, 4> x = {&a, &b, &c, &d};
  // Area vectors of the faces opposite each corner, turned outward (away from that corner).
  std::array<Vector3d, 4> n;
  double area = 0.0;
  for (int k = 0; k < 4; ++k) {
    const Vector3d& p = *x[(k + 1) % 4];
    const Vector3d& r = *x[(k + 2) % 4];
    const Vector3d& s = *x[(k + 3) % 4];
    n[k] = 0.5 * (r - p).cross(s - p);
    if (n[k].dot(*x[k] - p) > 0) n[k] = -n[k];
    area += n[k].norm();
  }
  const double inradius = 3.0 * q.volume / area;
  const Vector3d centre =
      (u.squaredNorm() * v.cross(w) + v.squaredNorm() * w.cross(u) + w.squaredNorm() * u.cross(v)) /
      (2.0 * det);
  q.radius_ratio = 3.0 * inradius / centre.norm();
  double cos_max = -1.0;  // the smallest dihedral angle has the largest -n_k . n_l
  double l_max = 0.0;
  for (int k = 0; k < 4; ++k) {
    for (int l = k + 1; l < 4; ++l) {
      cos_max = std::max(cos_max, -n[k].dot(n[l]) / (n[k].norm() * n[l].norm()));
      l_max = std::max(l_max, (*x[k] - *x[l]).norm());
    }
  }
  q.min_dihedral = std::acos(std::clamp(cos_max, -1.0, 1.0));
  q.aspect = l_max / (2.0 * std::sqrt(6.0) * inradius);
  return q;
}

std::array<double, 4> barycentric(const Vector3d& p, const Vector3d& a, const Vector3d& b,
                                  const Vector3d& c, const Vector3d& d) {
  const Vector3d u = b - a, v = c - a, w = d - a, e = p - a;
  const double det = det3(u, v, w);
  const double wb = det3(e, v, w) / det, wc = det3(u, e, w) / det, wd = det3(u, v, e) / det;
  return {1.0 - wb - wc - wd, wb, wc, wd};
}

}  // namespace odestudy::mesh
