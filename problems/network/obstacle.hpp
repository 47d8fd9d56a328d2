// Rigid obstacles for a spring network and their penalty contact force (lecture "Feder-Masse-
// Systeme", f_coll "Rückstoßkraft aus Kollision"; "Kollisionsantwort": force from the
// penetration depth along the surface normal):
//
//   f = k_contact d n      for a particle at depth d > 0 inside, n the outward normal,
//   potential  k_contact d^2 / 2,
//   df/dx = k_contact [ -n n^T + d kappa (I - n n^T) ]
//
// with kappa the surface curvature at the particle (1/rho for a sphere, rho the distance to
// its center; 0 for a plane). The second term is positive semi-definite: like the transverse
// term of a compressed spring it is dropped when a definite stiffness is asked for.
#pragma once

#include "odestudy/problems/spring.hpp"

namespace odestudy {

// Where a particle is inside an obstacle.
struct Penetration {
  double depth = 0.0;           // > 0 inside
  Vec3 normal = Vec3::UnitZ();  // outward unit normal of the surface
  double curvature = 0.0;       // of the surface along the normal's foot point
};

class Obstacle {
 public:
  enum class Shape { none, sphere, plane };

  static Obstacle none() { return Obstacle(); }
  static Obstacle sphere(const Vec3& center, double radius);
  // The half space n . x >= offset is free; n is normalized here (it must be nonzero).
  static Obstacle plane(const Vec3& normal, double offset);

  Shape shape() const { return shape_; }
  bool active() const { return shape_ != Shape::none; }
  const Vec3& center() const { return point_; }  // sphere
  double radius() const { return scalar_; }      // sphere
  const Vec3& normal() const { return point_; }  // plane
  double offset() const { return scalar_; }      // plane

  // True (and the penetration filled in) when x is strictly inside.
  bool penetrates(const Vec3& x, Penetration& p) const {
    if (shape_ == Shape::sphere) {
      const Vec3 q = x - point_;
      const double rho = q.norm();
      if (rho >= scalar_) return false;
      p.depth = scalar_ - rho;
      // At the very center the normal is undefined; any direction pushes the particle out.
      p.normal = rho > 0.0 ? Vec3(q / rho) : Vec3::UnitZ();
      p.curvature = rho > 0.0 ? 1.0 / rho : 0.0;
      return true;
    }
    if (shape_ == Shape::plane) {
      const double depth = scalar_ - point_.dot(x);
      if (depth <= 0.0) return false;
      p.depth = depth;
      p.normal = point_;
      p.curvature = 0.0;
      return true;
    }
    return false;
  }

 private:
  Shape shape_ = Shape::none;
  Vec3 point_ = Vec3::Zero();  // sphere center or plane normal
  double scalar_ = 0.0;        // sphere radius or plane offset
};

inline Obstacle Obstacle::sphere(const Vec3& center, double radius) {
  Obstacle o;
  o.shape_ = Shape::sphere;
  o.point_ = center;
  o.scalar_ = radius;
  return o;
}

inline Obstacle Obstacle::plane(const Vec3& normal, double offset) {
  Obstacle o;
  o.shape_ = Shape::plane;
  o.point_ = normal.normalized();
  o.scalar_ = offset;
  return o;
}

// f = k d n
inline Vec3 penalty_force(double k_contact, const Penetration& p) {
  return k_contact * p.depth * p.normal;
}

// k d^2 / 2
inline double penalty_potential(double k_contact, const Penetration& p) {
  return 0.5 * k_contact * p.depth * p.depth;
}

// df/dx = k [ -n n^T + d kappa (I - n n^T) ]; with `definite` the curvature term is dropped.
inline Mat3 penalty_stiffness(double k_contact, const Penetration& p, bool definite) {
  const Mat3 nnT = p.normal * p.normal.transpose();
  Mat3 K = -k_contact * nnT;
  if (!definite) K += k_contact * p.depth * p.curvature * (Mat3::Identity() - nnT);
  return K;
}

}  // namespace odestudy
