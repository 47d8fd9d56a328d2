// What the page draws of a particle problem, sent once per setup: the number of particles
// (their positions come with every frame), the triangles of the surface they span (the cloth's
// grid; a soft body's embedded surface when it is registered), the springs (every particle
// pair coupled by an off-diagonal block of K, so any spring network is drawn without knowing
// its builder), the pinned particles (inverse mass 0) and the obstacle (from the problem's
// obstacle parameters, where it has them).
//
// And the predicted largest stable step of every integrator on it, formed as the stability
// study's cloth prediction (analysis/stability.cpp, largest_stable_step): the method's
// oscillator limit at the fastest mode's damping ratio zeta_max, over omega_max. For the
// symplectic methods without damping that is 2 / omega_max; for first-order methods the
// stability interval along the mode's eigenvalue over omega_max.
#pragma once

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

#include "odestudy/analysis/spectrum.hpp"
#include "odestudy/problems/problem.hpp"

namespace odestudy::serve {

struct Scene {
  Eigen::Index particles = 0;
  std::vector<int> triangles;  // three particle indices each
  std::vector<int> springs;    // two particle indices each
  std::vector<int> pinned;
  nlohmann::json obstacle;  // {"shape": "none" | "sphere" | "plane", ...}
};

// p must be a particle problem (drag.hpp: not_particles); evaluates K once at the initial
// state (counted on p).
Scene describe(const Problem& p);
nlohmann::json scene_json(const Scene& s);

struct StepLimitPrediction {
  std::optional<double> h_max;  // nullopt: unconditional or no theory (see basis)
  bool unconditional = false;
  std::string basis;  // how it was formed, or why there is none
};
StepLimitPrediction predicted_step_limit(std::string_view integrator, const FastestMode& mode);
nlohmann::json prediction_json(const StepLimitPrediction& p);

}  // namespace odestudy::serve
