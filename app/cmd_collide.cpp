// odestudy collide: the naive against the consistent penalty response on the soft-body
// scenes (analysis/collide.hpp), one row per scene and method.
#include <fmt/format.h>

#include <fmt/ranges.h>
#include <cmath>

#include <algorithm>
#include <iostream>

#include "app/common.hpp"
#include "app/jobs.hpp"
#include "app/sweep_support.hpp"
#include "app/wire.hpp"
#include "odestudy/analysis/collide.hpp"

namespace odestudy::app {

template <>
struct wire::Fields<EnergyGain> {
  template <class Io>
  static void apply(Io& io, EnergyGain& g) {
    io(g.dt, g.gain, g.t_parted);
  }
};

template <>
struct wire::Fields<CollideRow> {
  template <class Io>
  static void apply(Io& io, CollideRow& r) {
    io(r.scene, r.method, r.depth_error, r.direction_flips, r.tunnelled_points, r.force_jump,
       r.energy_gain, r.cvode_error_test_failures, r.status, r.parameters, r.dt, r.t_end,
       r.k_contact);
  }
};

namespace {

struct CollideFlags {
  std::vector<std::string> scenes;
  std::vector<std::string> sets;
  bool quick = false;
  bool json = false;
};

nlohmann::json row_json(const CollideRow& r) {
  nlohmann::json gains = nlohmann::json::array();
  for (const EnergyGain& g : r.energy_gain)
    gains.push_back(
        {{"dt", g.dt}, {"gain", json_number(g.gain)}, {"t_parted", json_number(g.t_parted)}});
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

// The static cost estimate of a scene's job [s] (app/job_costs.hpp): the slab, hit at 5 m/s,
// costs most (CVODE on it above all), the others a few seconds; the full meshes about six
// times --quick.
double collide_cost(const std::string& scene, bool quick) {
  return (scene == "slab" ? 50.0 : 3.0) * (quick ? 1.0 : 6.0);
}

int print_collide(const CollideFlags& f, const std::vector<CollideRow>& rows) {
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
    std::vector<std::string> gain;
    for (const EnergyGain& g : r.energy_gain)
      gain.push_back(std::isnan(g.gain) ? std::string("-") : fmt::format("{:.2e}", g.gain));
    const std::string gains = fmt::format("{}", fmt::join(gain, " "));
    fmt::print("{:<6} {:<10} {:>11} {:>6} {:>9} {:>10.3g} {:>28} {:>6}  {}\n", r.scene, r.method,
               r.depth_error ? fmt::format("{:.3g}", *r.depth_error) : "-", opt(r.direction_flips),
               opt(r.tunnelled_points), r.force_jump, gains, r.cvode_error_test_failures, r.status);
  }
  fmt::print(
      "h = 0.5 x 2 / omega_bound per scene (velocity Verlet); depth_err relative to the "
      "pressed depth\n");
  return 0;
}

// One job per (scene, method).
Plan collide_plan(const CollideFlags& f) {
  const std::vector<std::string> known = collide_scenes();
  for (const std::string& s : f.scenes)
    if (std::find(known.begin(), known.end(), s) == known.end())
      throw UsageError(
          fmt::format("--scene: invalid value '{}'; accepted: {}", s, fmt::join(known, ", ")));
  struct State {
    CollideFlags flags;
    std::vector<std::string> scenes;
    Progress progress;
  };
  auto st = std::make_shared<State>();
  st->flags = f;
  st->scenes = f.scenes.empty() ? known : f.scenes;
  // A bad --set exits 2 here, before any job runs.
  for (const std::string& scene : st->scenes) {
    try {
      check_collide_scene(scene, f.quick, f.sets);
    } catch (const InvalidParameter& e) {
      throw UsageError(fmt::format("--set (softbodies, scene {}): {}", scene, e.what()));
    }
  }
  static constexpr const char* kMethods[] = {"naive", "consistent"};
  Plan plan;
  plan.what = "collide";
  for (const std::string& scene : st->scenes)
    for (const char* method : kMethods)
      plan.jobs.push_back(
          {fmt::format("collide {} {}", scene, method), collide_cost(scene, f.quick), {}});
  plan.run = [st](std::size_t i, const std::vector<const Bytes*>&) {
    const std::string& scene = st->scenes[i / 2];
    const char* method = kMethods[i % 2];
    st->progress.step(2 * st->scenes.size(), fmt::format("collide {} {}", scene, method));
    return wire::encode(collide_row(scene, method, st->flags.quick, st->flags.sets));
  };
  plan.finish = [st](std::vector<JobResult>& results, const RunInfo&) {
    st->progress.done();
    throw_on_failure(results);
    std::vector<CollideRow> rows;
    for (const JobResult& r : results) rows.push_back(wire::decode<CollideRow>(r.bytes));
    return print_collide(st->flags, rows);
  };
  return plan;
}

}  // namespace

Action add_collide(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "collide", "Naive against consistent penalty response on the soft-body contact scenes");
  auto f = std::make_shared<CollideFlags>();
  cmd->add_option("--scene", f->scenes, "Scene (repeatable; default: pair, slab, press, self)");
  cmd->add_option("--set", f->sets,
                  "NAME=VALUE: a softbodies parameter over the scene's own (repeatable; not "
                  "scene or response)");
  cmd->add_flag("--quick", f->quick, "Coarser meshes (3 cm), two step sizes for the energy");
  cmd->add_flag("--json", f->json, "Machine-readable output on stdout: {\"rows\": [...]}");
  return planned_action(cmd, [f] { return collide_plan(*f); });
}

}  // namespace odestudy::app
