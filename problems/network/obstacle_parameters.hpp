// The obstacle as parameters: the choice none | sphere | plane, the sphere's center and
// radius, the plane n . x = offset and the penalty stiffness k_contact (obstacle.hpp), the
// same names for every builder of the spring network (the cloth, the soft body); only the
// defaults differ, so that the default obstacle lies clear of the builder's default body.
#pragma once

#include <vector>

#include "odestudy/problems/network/obstacle.hpp"
#include "odestudy/problems/parameters.hpp"

namespace odestudy {

struct ObstacleDefaults {
  Vec3 sphere_center = Vec3::Zero();
  double sphere_radius = 1.0;
  double plane_offset = 0.0;  // the normal defaults to +z
};

// obstacle, sphere_x, sphere_y, sphere_z, sphere_radius, plane_nx, plane_ny, plane_nz,
// plane_offset, k_contact.
std::vector<ParameterSpec> obstacle_parameters(const ObstacleDefaults& d);

// The obstacle the parameters name; throws InvalidParameter for a zero plane normal. Whether
// it starts clear of the body is the builder's check.
Obstacle obstacle_of(const Parameters& p);

}  // namespace odestudy
