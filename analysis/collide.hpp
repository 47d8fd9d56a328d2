// The naive against the consistent penalty response on the same scenes (problems/softbodies/),
// what the notes claim of them ("Konsistente Penalty Forces": the naive force is implausible
// and lets points tunnel through thin parts, the consistent one does not), measured:
//
//   depth_error        press: max over the block's penetrating vertices of |d - d_true| /
//                      depth, d_true the vertex's distance below the box's top face, at the
//                      initial state (where the pressed depth is known); an unreached vertex
//                      (no depth, no force) counts with d = 0
//   direction_flips    slab: sign changes of r_z, the force's direction on a sphere vertex in
//                      contact with the slab, between consecutive steps in contact (the naive
//                      closest surface switches sides at the slab's midplane)
//   tunnelled_points   slab: sphere vertices that end on the slab's far side: below its
//                      deformed midsurface (the mean height of the slab's column of vertices
//                      nearest to them) and not inside the slab (a vertex in its lower half
//                      has not passed through it)
//   deepest_over_half_thickness  slab: the deepest a sphere vertex in contact lies below the
//                      slab's deformed top (its column's midsurface + t / 2) over the run, over
//                      t / 2: above 1 the vertex has crossed the midsurface, where the naive
//                      closest surface point is on the far face (the notes' tunnelling case)
//   force_jump         max_k |F_(k+1) - F_k| / max_k |F_k|, F the contact forces on all
//                      particles after step k (Euclidean norms): a continuous force gives
//                      O(h), a discontinuous one a jump that does not shrink with h
//   energy_gain        (E(t_p) - E(0)) / E(0) of the undamped scene (kd = 0) over one bounce:
//                      t_p the first step after contact at which no point penetrates (E has
//                      no penalty term, so both ends must be free of contact) and the two
//                      sides of the contact move apart (collide_separating), the run going
//                      on past t_end up to 4 t_end for it; at h, h/2, h/4 (--quick: h, h/2);
//                      none (NaN) when the scene starts in contact (press) or never parts
//   cvode_error_test_failures  CVODE BDF's rejected steps to t_end (default tolerances)
//
// Runs: velocity Verlet at h = 0.5 x 2 / omega_bound, omega_bound^2 = max_p (sum of the
// stiffnesses at p x 4 + k_contact x 4) / m_p (a Gershgorin bound on the spring network's
// highest frequency, with the contact's four reactions), rounded down to divide t_end.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "odestudy/problems/parameters.hpp"
#include "odestudy/problems/problem.hpp"

namespace odestudy {

struct EnergyGain {
  double dt = 0.0;
  double gain = 0.0;      // NaN: not measured (see energy_gain above)
  double t_parted = 0.0;  // t_p, NaN with the gain
};

struct CollideRow {
  std::string scene, method;
  std::optional<double> depth_error;
  std::optional<long> direction_flips;
  std::optional<long> tunnelled_points;
  std::optional<double> deepest_over_half_thickness;
  double force_jump = 0.0;
  std::vector<EnergyGain> energy_gain;
  long cvode_error_test_failures = 0;
  std::string status;  // ok, or what failed
  // The problem's parameters as name=value, and the run's dt, t_end, k_contact.
  std::vector<std::pair<std::string, std::string>> parameters;
  double dt = 0.0, t_end = 0.0, k_contact = 0.0;
};

std::vector<std::string> collide_scenes();

class SoftBodies;
// Pieces of the measurements, for tests on constructed states y (positions, then velocities):
// whether a point of one body is inside another (a contact not in an inverted tet);
// whether the two sides of the contact move apart, (v_A - v_B) . (c_A - c_B) > 0 with the
// mass-weighted centres c and mean velocities v of the sides (side[p]: particle p's, 0 or 1;
// the first body against the others, a single body's halves about its rest centre);
// the slab scene's tunnelled points at y; its deepest contact below the slab's deformed top.
bool collide_penetrating(const SoftBodies& s, const Vec& y);
bool collide_separating(const SoftBodies& s, const std::vector<char>& side, const Vec& y);
std::vector<char> collide_contact_sides(const SoftBodies& s);
long collide_tunnelled_points(const SoftBodies& slab_scene, const Vec& y);
// The deepest a sphere vertex in contact with the slab lies below the slab's deformed top at y
// (deepest_over_half_thickness's numerator), none without such a contact.
std::optional<double> collide_depth_below_top(const SoftBodies& slab_scene, const Vec& y);
// One scene and method (naive | consistent); quick: coarser meshes and fewer step sizes; sets:
// the scene's parameters as name=value over the study's own (any softbodies parameter but scene
// and response; throws InvalidParameter on a bad one, before anything runs).
CollideRow collide_row(const std::string& scene, const std::string& method, bool quick,
                       const std::vector<std::string>& sets = {});
// The row in pieces, for jobs of their own (one velocity Verlet run, one per step size, one
// CVODE run): the run gives every field but the energy gains and CVODE's count;
// collide_energy_gain the gain at h / 2^k, k < collide_energy_steps(quick); collide_cvode
// CVODE's count and its status ("" when it finished); complete_row merges them into the run's
// row as collide_row does.
struct CvodeCount {
  long error_test_failures = 0;
  std::string status;
};
CollideRow collide_run(const std::string& scene, const std::string& method, bool quick,
                       const std::vector<std::string>& sets = {});
int collide_energy_steps(bool quick);
EnergyGain collide_energy_gain(const std::string& scene, const std::string& method, bool quick,
                               const std::vector<std::string>& sets, int k);
CvodeCount collide_cvode(const std::string& scene, const std::string& method, bool quick,
                         const std::vector<std::string>& sets = {});
void complete_row(CollideRow& row, std::vector<EnergyGain> gains, const CvodeCount& cvode);
// Builds the scene as collide_row would, runs nothing: throws InvalidParameter where it would.
void check_collide_scene(const std::string& scene, bool quick,
                         const std::vector<std::string>& sets);

// The notes' picture "inkonsistent / konsistent" from our own run: one state of the slab scene
// (collide_row's setup), that of the deepest penetration of the run with response `run` (the
// step at which a sphere vertex in contact with the slab lies deepest below the slab's deformed
// top, its midsurface at the vertex's column plus half the thickness; the earliest of equals),
// with both responses evaluated on that same state, cut by the plane y = plane_y through the
// sphere's centre (the mean of its vertices). The consistent run by default: a state that
// response itself reaches (the naive run's deepest state has the sphere already pulled into the
// slab by the naive force), on which the naive field already turns round.
struct CutForce {
  bool resolved = false;  // false: unreached (no depth, no force)
  double depth = 0.0;
  std::array<double, 3> direction{}, force{};  // r and F = k_contact max(d, 0) r
};
struct CutPoint {
  std::uint32_t body = 0, vertex = 0;  // penetrating vertex `vertex` of body `body` (0: sphere)
  std::array<double, 3> position{};
  std::optional<CutForce> naive, consistent;  // none: not a contact of that response
};
struct CollideCut {
  std::vector<std::pair<std::string, std::string>> parameters;  // the slab scene's, name=value
  std::string run;  // the response of the run whose state is cut
  double dt = 0.0, t_end = 0.0, k_contact = 0.0;
  long step = 0;                 // of that run (step 0 the initial state)
  double t = 0.0;                // step * dt
  double depth_below_top = 0.0;  // of the deepest sphere vertex in contact at that step [m]
  double plane_y = 0.0, half_width = 0.0;    // the cut: |y - plane_y| <= half_width (half a cell)
  double midplane_z = 0.0, thickness = 0.0;  // the slab at rest
  // The polygons (x, z) in which the plane cuts each body's tets, body 0 the sphere.
  std::vector<std::vector<std::vector<std::array<double, 2>>>> polygons;
  // The slab's deformed midsurface along the cut: (mean x, mean z) of each column of its
  // vertices in the row nearest to plane_y (collide_row's tunnelling reference).
  std::vector<std::array<double, 2>> midsurface;
  std::vector<CutPoint> points;  // every contact of either response with |y - plane_y| <= w
  // Of the sphere's points among them, how many each response pushes up (F_z > 0) and down.
  struct Signs {
    long up = 0, down = 0;
  } naive_signs, consistent_signs;
  std::vector<double> positions;  // the state's positions x (3 per particle)
};
CollideCut collide_cut(bool quick, const std::vector<std::string>& sets = {},
                       const std::string& run = "consistent");

}  // namespace odestudy
