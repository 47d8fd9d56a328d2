// Soft bodies in contact: two or more volumetric mass-spring bodies (problems/softbody/: every
// tet vertex a mass, every tet edge a spring) in one spring network, with collision detection
// and penalty response between them, and within a body that tests itself, inside every force
// evaluation (body_contact.hpp):
//
//   M x'' = f_springs(x, v) + m g (0, 0, -1) + f_contact(x),
//   f_contact: k_contact d r on each penetrating vertex, -b_j k_contact d r on the vertices of
//              the tet it is in (naive or consistent depth d and direction r, response.hpp).
//
// Each body is built by the soft-body builder (softbody_description) from its own parameters
// (shape, size, position, rigid velocity, pins) over a mesh of its own: the mesher's
// (mesh/tet_mesh.hpp) for the built-in shapes, or a structured box (collision/box_mesh.hpp)
// where a scene needs flat faces, a thin slab or a U. The bodies' networks are joined into
// one (particles and springs in body order).
//
// Scenes (scene=...):
//   pair   a sphere of the given radius and a box (the mesher's 2:1:1 box, as long as the
//          sphere's diameter) gap apart along x, closing at `speed` (each at speed / 2):
//          no pins, no gravity by default, so momentum is conserved through the collision;
//   slab   a sphere of that radius falling at `speed` onto a thin square slab (side 6 radii,
//          `thickness` thick, structured, its rim pinned), gap above it: the notes'
//          tunnelling case, the slab's midplane z = 0;
//   press  the mesher's 2:1:1 box (0.12 x 0.06 x 0.06 m and its layer of one spacing, at rest)
//          placed `depth` deep into a structured box 0.1 m high whose bottom is pinned, square,
//          whole cells and at least one cell wider than the block on every side: a penetrating
//          vertex's true depth is its distance below the top face (for the depth error);
//   self   a structured U (arms 2 x 2 x 4 cells, 3 cells apart, on a 7 x 2 x 2 base) testing
//          itself, its arms closing at speed / 2 each at the tips (linear in height).
//
// Defaults from the physics: spacing 2 cm, E = 1e5 Pa, density 1000 kg/m^3 (the soft body's),
// k_contact = E x spacing (the stiffness a cube of side spacing has against compression, so
// the penalty is as stiff as the material it stands for), the detection's cell size the mean
// rest edge length, g = 0.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "odestudy/problems/network/spring_network.hpp"
#include "odestudy/problems/registry.hpp"
#include "odestudy/problems/softbodies/body_contact.hpp"

namespace odestudy {

// What a scene knows of its own geometry (for the measurements of `odestudy collide`).
struct SceneFacts {
  std::string scene;
  std::vector<std::string> body_names;
  double k_contact = 0.0;  // in use (the default resolved)
  // press: body 0 pressed into body 1, whose top face is z = top_z; pressed_depth the depth
  // of body 0's lowest vertex.
  double top_z = 0.0, pressed_depth = 0.0;
  // slab: the falling body 0 and the slab, body 1, with midplane z = midplane_z.
  double midplane_z = 0.0, thickness = 0.0;
};

class SoftBodies final : public SpringNetwork {
 public:
  // Throws InvalidParameter for a scene the parameters cannot build (a depth deeper than the
  // block or the box).
  explicit SoftBodies(const Parameters& p);

  const BodyContact& contact() const { return *contact_; }
  const SceneFacts& facts() const { return facts_; }
  // The body of each particle's range: body b's vertex v is particle contact().particle(b, v).
  std::size_t bodies() const { return contact_->bodies().size(); }

  // The network's initial state; a trajectory starts there, so the contacts' history
  // (body_contact.hpp) is forgotten.
  Vec initial_state() const override;
  // The deepest resolved contact depth at y (0 when nothing penetrates).
  std::optional<double> penetration(CRef y) const override;
  // Half the thinnest body's smallest extent: deeper, a point has passed the middle of a thin
  // part, where the naive depth turns round.
  std::optional<PenetrationLimit> penetration_limit() const override;
  std::vector<WorkCounter> work_counters() const override { return contact_->work_counters(); }

 private:
  struct Scene;
  static Scene build(const Parameters& p);
  SoftBodies(const Parameters& p, Scene scene);
  std::shared_ptr<const BodyContact> contact_;
  SceneFacts facts_;
  double limit_ = 0.0;
};

std::vector<ParameterSpec> softbodies_parameters();
const ProblemEntry& softbodies_entry();

}  // namespace odestudy
