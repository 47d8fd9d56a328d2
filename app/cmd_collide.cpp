// odestudy collide: the naive against the consistent penalty response on the soft-body
// scenes (analysis/collide.hpp), one row per scene and method.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <iostream>

#include "app/common.hpp"
#include "odestudy/analysis/collide.hpp"

namespace odestudy::app {

namespace {

struct CollideFlags {
  std::vector<std::string> scenes;
  bool quick = false;
  bool json = false;
};

nlohmann::json row_json(const CollideRow& r) {
  nlohmann::json gains = nlohmann::json::array();
  for (const EnergyGain& g : r.energy_gain)
    gains.push_back({{"dt", g.dt}, {"gain", json_number(g.gain)}});
  nlohmann::json parameters = nlohmann::json::object();
  for (const auto& [name, value] : r.parameters) parameters[name] = value;
  parameters["dt"] = r.dt;
  parameters["t_end"] = r.t_end;
  parameters["k_contact_in_use"] = r.k_contact;
  parameters["integrator"] = "velocity-verlet";
  const auto optional_count = [](const std::optional<long>& v) {
    return v ? nlohmann::json(*v) : nlohmann::json();
  };
  return {{"scene", r.scene},
          {"method", r.method},
          {"depth_error", json_number(r.depth_error)},
          {"direction_flips", optional_count(r.direction_flips)},
          {"tunnelled_points", optional_count(r.tunnelled_points)},
          {"force_jump", json_number(r.force_jump)},
          {"energy_gain_per_bounce", gains},
          {"cvode_error_test_failures", r.cvode_error_test_failures},
          {"status", r.status},
          {"parameters", parameters}};
}

int collide_command(const CollideFlags& f) {
  const std::vector<std::string> known = collide_scenes();
  for (const std::string& s : f.scenes)
    if (std::find(known.begin(), known.end(), s) == known.end())
      throw UsageError(
          fmt::format("--scene: invalid value '{}'; accepted: {}", s, fmt::join(known, ", ")));
  const std::vector<std::string> scenes = f.scenes.empty() ? known : f.scenes;
  std::vector<CollideRow> rows;
  for (const std::string& scene : scenes)
    for (const char* method : {"naive", "consistent"})
      rows.push_back(collide_row(scene, method, f.quick));
  if (f.json) {
    nlohmann::json j = {{"rows", nlohmann::json::array()}};
    for (const CollideRow& r : rows) j["rows"].push_back(row_json(r));
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  const auto opt = [](const std::optional<long>& v) {
    return v ? fmt::format("{}", *v) : std::string("-");
  };
  fmt::print("{:<6} {:<10} {:>11} {:>6} {:>9} {:>10} {:>28} {:>6}  {}\n", "scene", "method",
             "depth_err", "flips", "tunnelled", "force_jump", "energy gain at h, h/2, h/4", "netf",
             "status");
  for (const CollideRow& r : rows) {
    std::string gains;
    for (const EnergyGain& g : r.energy_gain)
      gains += (gains.empty() ? "" : " ") + fmt::format("{:.2e}", g.gain);
    fmt::print("{:<6} {:<10} {:>11} {:>6} {:>9} {:>10.3g} {:>28} {:>6}  {}\n", r.scene, r.method,
               r.depth_error ? fmt::format("{:.3g}", *r.depth_error) : "-", opt(r.direction_flips),
               opt(r.tunnelled_points), r.force_jump, gains, r.cvode_error_test_failures, r.status);
  }
  fmt::print(
      "h = 0.5 x 2 / omega_bound per scene (velocity Verlet); depth_err relative to the "
      "pressed depth\n");
  return 0;
}

}  // namespace

Action add_collide(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "collide", "Naive against consistent penalty response on the soft-body contact scenes");
  auto f = std::make_shared<CollideFlags>();
  cmd->add_option("--scene", f->scenes, "Scene (repeatable; default: pair, slab, press, self)");
  cmd->add_flag("--quick", f->quick, "Coarser meshes (3 cm), two step sizes for the energy");
  cmd->add_flag("--json", f->json, "Machine-readable output on stdout: {\"rows\": [...]}");
  return [f]() { return collide_command(*f); };
}

}  // namespace odestudy::app
