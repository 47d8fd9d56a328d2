#include "app/serve/scene.hpp"

#include <fmt/format.h>

#include <cmath>
#include <set>
#include <utility>

#include "odestudy/analysis/stability.hpp"
#include "odestudy/problems/cloth/grid.hpp"
#include "odestudy/problems/spring.hpp"

namespace odestudy::serve {

namespace {

// The surface of a problem's particles, by problem: the cloth's n x n grid, two triangles per
// cell (particle (i, j) is grid_index(n, i, j)). Others have none yet (points and springs).
std::vector<int> surface(const Problem& p) {
  std::vector<int> t;
  if (p.name() == "cloth") {
    const Eigen::Index n = p.parameters().integer("n");
    for (Eigen::Index j = 0; j + 1 < n; ++j)
      for (Eigen::Index i = 0; i + 1 < n; ++i) {
        const auto a = static_cast<int>(grid_index(n, i, j));
        const auto b = static_cast<int>(grid_index(n, i + 1, j));
        const auto c = static_cast<int>(grid_index(n, i + 1, j + 1));
        const auto d = static_cast<int>(grid_index(n, i, j + 1));
        t.insert(t.end(), {a, b, c, a, c, d});
      }
  }
  return t;
}

nlohmann::json obstacle(const Parameters& p) {
  if (!p.has("obstacle") || p.choice("obstacle") == "none") return {{"shape", "none"}};
  if (p.choice("obstacle") == "sphere")
    return {{"shape", "sphere"},
            {"center", {p.real("sphere_x"), p.real("sphere_y"), p.real("sphere_z")}},
            {"radius", p.real("sphere_radius")}};
  // The free half space n . x >= offset with n normalized (problems/cloth/obstacle.hpp).
  const Vec3 n = Vec3(p.real("plane_nx"), p.real("plane_ny"), p.real("plane_nz")).normalized();
  return {
      {"shape", "plane"}, {"normal", {n.x(), n.y(), n.z()}}, {"offset", p.real("plane_offset")}};
}

}  // namespace

Scene describe(const Problem& p) {
  const MechanicalSystem& m = *p.mechanical();
  Scene s;
  s.particles = m.dofs() / 3;
  s.triangles = surface(p);
  const Vec y0 = p.initial_state();
  SpMat K;
  if (m.force_jacobians(0.0, y0.head(m.dofs()), y0.tail(m.dofs()), &K, nullptr,
                        Stiffness::spring)) {
    std::set<std::pair<int, int>> pairs;
    for (int k = 0; k < K.outerSize(); ++k)
      for (SpMat::InnerIterator it(K, k); it; ++it) {
        const auto i = static_cast<int>(it.row() / 3), j = static_cast<int>(it.col() / 3);
        if (i < j) pairs.emplace(i, j);
      }
    for (const auto& [i, j] : pairs) s.springs.insert(s.springs.end(), {i, j});
  }
  for (Eigen::Index q = 0; q < s.particles; ++q)
    if (m.inverse_mass().segment<3>(3 * q).isZero()) s.pinned.push_back(static_cast<int>(q));
  s.obstacle = obstacle(p.parameters());
  return s;
}

nlohmann::json scene_json(const Scene& s) {
  return {{"particles", s.particles},
          {"triangles", s.triangles},
          {"springs", s.springs},
          {"pinned", s.pinned},
          {"obstacle", s.obstacle}};
}

StepLimitPrediction predicted_step_limit(std::string_view integrator, const FastestMode& mode) {
  StepLimitPrediction out;
  const StabilityTheory* theory = stability_theory(integrator);
  if (theory == nullptr || !theory->oscillator_limit) {
    out.basis = fmt::format("no stability theory for {} in the table", integrator);
    return out;
  }
  const double zeta = mode.damping_ratio();
  const auto limit = theory->oscillator_limit(zeta);
  if (!limit) {
    out.basis =
        fmt::format("no theory for {} at damping ratio zeta_max = {:.3g}", integrator, zeta);
  } else if (std::isinf(*limit)) {
    out.unconditional = true;
    out.basis = fmt::format("unconditionally stable at zeta_max = {:.3g}", zeta);
  } else if (mode.omega > 0.0) {
    out.h_max = *limit / mode.omega;
    out.basis = fmt::format("oscillator limit {:.4g} at zeta_max = {:.3g} over omega_max = {:.4g}",
                            *limit, zeta, mode.omega);
  } else {
    out.unconditional = true;
    out.basis = "no stiffness at the initial state (omega_max = 0)";
  }
  return out;
}

nlohmann::json prediction_json(const StepLimitPrediction& p) {
  return {{"h_max", p.h_max ? nlohmann::json(*p.h_max) : nlohmann::json()},
          {"unconditional", p.unconditional},
          {"basis", p.basis}};
}

}  // namespace odestudy::serve
