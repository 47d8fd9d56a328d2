#include "odestudy/problems/network/obstacle_parameters.hpp"

namespace odestudy {

std::vector<ParameterSpec> obstacle_parameters(const ObstacleDefaults& d) {
  return {
      ParameterSpec::choice("obstacle", {"none", "sphere", "plane"}, 0,
                            "rigid obstacle with a penalty contact force"),
      ParameterSpec::real("sphere_x", d.sphere_center.x(), -1e300, 1e300, false,
                          "sphere center x [m]"),
      ParameterSpec::real("sphere_y", d.sphere_center.y(), -1e300, 1e300, false,
                          "sphere center y [m]"),
      ParameterSpec::real("sphere_z", d.sphere_center.z(), -1e300, 1e300, false,
                          "sphere center z [m]"),
      ParameterSpec::positive("sphere_radius", d.sphere_radius, "sphere radius [m]"),
      ParameterSpec::real("plane_nx", 0.0, -1e300, 1e300, false, "plane normal x"),
      ParameterSpec::real("plane_ny", 0.0, -1e300, 1e300, false, "plane normal y"),
      ParameterSpec::real("plane_nz", 1.0, -1e300, 1e300, false, "plane normal z"),
      ParameterSpec::real("plane_offset", d.plane_offset, -1e300, 1e300, false,
                          "plane n . x = offset (n normalized); n . x > offset is free [m]"),
      ParameterSpec::non_negative("k_contact", 1e4, "penalty stiffness of the obstacle [N/m]"),
  };
}

Obstacle obstacle_of(const Parameters& p) {
  const std::string& shape = p.choice("obstacle");
  if (shape == "sphere")
    return Obstacle::sphere(Vec3(p.real("sphere_x"), p.real("sphere_y"), p.real("sphere_z")),
                            p.real("sphere_radius"));
  if (shape == "plane") {
    const Vec3 normal(p.real("plane_nx"), p.real("plane_ny"), p.real("plane_nz"));
    if (normal.norm() == 0.0)
      throw InvalidParameter(
          "parameter plane_nx, plane_ny, plane_nz: the plane normal (0, 0, 0) is zero; "
          "accepted: a nonzero vector");
    return Obstacle::plane(normal, p.real("plane_offset"));
  }
  return Obstacle::none();
}

}  // namespace odestudy
