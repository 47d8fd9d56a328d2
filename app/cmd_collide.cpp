// odestudy collide: the naive against the consistent penalty response on the soft-body
// scenes (analysis/collide.hpp), one row per scene and method.
#include <fmt/format.h>

#include <fmt/ranges.h>
#include <cmath>

#include <algorithm>
#include <cmath>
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
    io(r.scene, r.method, r.depth_error, r.direction_flips, r.tunnelled_points,
       r.deepest_over_half_thickness, r.force_jump, r.energy_gain, r.cvode_error_test_failures,
       r.status, r.parameters, r.dt, r.t_end, r.k_contact);
  }
};

template <>
struct wire::Fields<CvodeCount> {
  template <class Io>
  static void apply(Io& io, CvodeCount& c) {
    io(c.error_test_failures, c.status);
  }
};

namespace {

struct CollideFlags {
  std::vector<std::string> scenes;
  std::vector<std::string> sets;
  std::string cut;  // --cut FILE: the slab's cut (analysis/collide.hpp, CollideCut) as JSON
  // --sweep NAME=V1,V2,...: a grid of scene parameters (the product over the flags), one
  // velocity Verlet run per point, scene and method (no energy gains, no CVODE).
  std::vector<std::string> sweep;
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
          {"deepest_over_half_thickness", json_number(r.deepest_over_half_thickness)},
          {"force_jump", json_number(r.force_jump)},
          {"energy_gain_per_bounce", gains},
          {"cvode_error_test_failures", r.cvode_error_test_failures},
          {"status", r.status},
          {"parameters", parameters}};
}

nlohmann::json cut_json(const CollideCut& c) {
  const auto force = [](const std::optional<CutForce>& f) {
    if (!f) return nlohmann::json();
    return nlohmann::json{{"resolved", f->resolved},
                          {"depth", f->depth},
                          {"direction", f->direction},
                          {"force", f->force}};
  };
  nlohmann::json points = nlohmann::json::array();
  for (const CutPoint& p : c.points)
    points.push_back({{"body", p.body == 0 ? "sphere" : "slab"},
                      {"vertex", p.vertex},
                      {"position", p.position},
                      {"naive", force(p.naive)},
                      {"consistent", force(p.consistent)}});
  nlohmann::json parameters = nlohmann::json::object();
  for (const auto& [name, value] : c.parameters) parameters[name] = value;
  const auto signs = [](const CollideCut::Signs& s) {
    return nlohmann::json{{"up", s.up}, {"down", s.down}};
  };
  return {
      {"scene", "slab"},
      {"run", c.run},
      {"step", c.step},
      {"t", c.t},
      {"dt", c.dt},
      {"t_end", c.t_end},
      {"k_contact", c.k_contact},
      {"depth_below_top", c.depth_below_top},
      {"plane_y", c.plane_y},
      {"half_width", c.half_width},
      {"midplane_z", c.midplane_z},
      {"thickness", c.thickness},
      {"force_signs", {{"naive", signs(c.naive_signs)}, {"consistent", signs(c.consistent_signs)}}},
      {"polygons", {{"sphere", c.polygons.at(0)}, {"slab", c.polygons.at(1)}}},
      {"midsurface", c.midsurface},
      {"points", points},
      {"parameters", parameters},
      {"positions", c.positions}};
}

// One scene with the parameters over its own: --set's, then one point of the --sweep grid.
struct Case {
  std::string scene;
  std::vector<std::string> sets;
};

// The grid's axes from --sweep NAME=V1,V2,... (in the flags' order, values as typed); throws
// UsageError on a malformed flag, a name given twice or also by --set.
std::vector<std::pair<std::string, std::vector<std::string>>> sweep_axes(const CollideFlags& f) {
  std::vector<std::pair<std::string, std::vector<std::string>>> axes;
  for (const std::string& a : f.sweep) {
    const auto bad = [&](const std::string& why) {
      return UsageError(
          fmt::format("--sweep: invalid value '{}'; accepted: NAME=V1,V2,... ({})", a, why));
    };
    std::pair<std::string, std::string> nv;
    try {
      nv = split_assignment(a);
    } catch (const InvalidParameter&) {
      throw bad("no NAME=");
    }
    std::vector<std::string> values;
    std::size_t from = 0;
    for (;;) {
      const std::size_t comma = nv.second.find(',', from);
      values.push_back(nv.second.substr(from, comma - from));
      if (values.back().empty()) throw bad("an empty value");
      if (comma == std::string::npos) break;
      from = comma + 1;
    }
    for (const auto& [name, _] : axes)
      if (name == nv.first) throw bad(nv.first + " swept twice");
    for (const std::string& set : f.sets)
      if (split_assignment(set).first == nv.first) throw bad(nv.first + " also set by --set");
    axes.emplace_back(nv.first, std::move(values));
  }
  return axes;
}

// Every scene's case, times every point of the grid (the last axis fastest).
std::vector<Case> collide_cases(
    const std::vector<std::string>& scenes, const CollideFlags& f,
    const std::vector<std::pair<std::string, std::vector<std::string>>>& axes) {
  std::vector<Case> cases;
  for (const std::string& scene : scenes) {
    std::vector<std::vector<std::string>> points = {f.sets};
    for (const auto& [name, values] : axes) {
      std::vector<std::vector<std::string>> next;
      for (const auto& point : points)
        for (const std::string& v : values) {
          next.push_back(point);
          next.back().push_back(name + "=" + v);
        }
      points = std::move(next);
    }
    for (auto& point : points) cases.push_back({scene, std::move(point)});
  }
  return cases;
}

// A row's jobs: the velocity Verlet run with its measurements, the energy gain at each step
// size, CVODE's run.
struct Piece {
  enum Kind { run, energy, cvode } kind = run;
  int k = 0;  // energy: the gain at h / 2^k
};
std::vector<Piece> row_pieces(bool quick, bool sweep) {
  std::vector<Piece> pieces = {{Piece::run, 0}};
  if (sweep) return pieces;
  for (int k = 0; k < collide_energy_steps(quick); ++k) pieces.push_back({Piece::energy, k});
  pieces.push_back({Piece::cvode, 0});
  return pieces;
}

// The static cost estimates of a piece [s] (app/job_costs.hpp), from one timed `collide
// --quick` (the full meshes about six times that): the slab, hit at 5 m/s, costs most, CVODE
// on it above all; the others a few seconds; an energy run at h / 2^k costs 2^k runs at h.
double piece_cost(const std::string& scene, const Piece& p, bool quick) {
  const double run = scene == "slab" ? 2.0 : 0.3;
  const double cost = p.kind == Piece::run      ? run
                      : p.kind == Piece::energy ? 0.5 * run * std::pow(2.0, p.k)
                                                : (scene == "slab" ? 40.0 : 2.0);
  return cost * (quick ? 1.0 : 6.0);
}

std::string piece_label(const std::string& scene, const char* method, const Piece& p) {
  if (p.kind == Piece::run) return fmt::format("collide {} {}", scene, method);
  if (p.kind == Piece::cvode) return fmt::format("collide {} {} cvode", scene, method);
  return fmt::format("collide {} {} energy h/{}", scene, method, 1 << p.k);
}

// The cut: one velocity Verlet run of the slab and two evaluations.
double cut_cost(bool quick) {
  return quick ? 3.0 : 18.0;
}

// The sweep's rows: the swept values and the run's measurements (a sweep runs no energy gains
// and no CVODE: those fields are left out).
int print_sweep(const CollideFlags& f,
                const std::vector<std::pair<std::string, std::vector<std::string>>>& axes,
                const std::vector<CollideRow>& rows) {
  const auto value = [](const CollideRow& r, const std::string& name) {
    for (const auto& [n, v] : r.parameters)
      if (n == name) return v;
    return std::string();
  };
  if (f.json) {
    nlohmann::json grid = nlohmann::json::array();  // the axes in the flags' order
    for (const auto& [name, values] : axes) grid.push_back({{"name", name}, {"values", values}});
    nlohmann::json j = {{"sweep", grid}, {"rows", nlohmann::json::array()}};
    for (const CollideRow& r : rows) {
      nlohmann::json row = row_json(r);
      row.erase("energy_gain_per_bounce");
      row.erase("cvode_error_test_failures");
      j["rows"].push_back(std::move(row));
    }
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  const auto opt = [](const auto& v, const char* spec) {
    return v ? fmt::format(fmt::runtime(spec), *v) : std::string("-");
  };
  fmt::print("{:<6} ", "scene");
  for (const auto& axis : axes) fmt::print("{:>10} ", axis.first);
  fmt::print("{:<10} {:>6} {:>9} {:>14} {:>10}  {}\n", "method", "flips", "tunnelled",
             "deepest/(t/2)", "force_jump", "status");
  for (const CollideRow& r : rows) {
    fmt::print("{:<6} ", r.scene);
    for (const auto& axis : axes) fmt::print("{:>10} ", value(r, axis.first));
    fmt::print("{:<10} {:>6} {:>9} {:>14} {:>10.3g}  {}\n", r.method, opt(r.direction_flips, "{}"),
               opt(r.tunnelled_points, "{}"), opt(r.deepest_over_half_thickness, "{:.3f}"),
               r.force_jump, r.status);
  }
  return 0;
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

// Per (scene, method) the jobs of row_pieces; --cut one more.
Plan collide_plan(const CollideFlags& f) {
  const std::vector<std::string> known = collide_scenes();
  for (const std::string& s : f.scenes)
    if (std::find(known.begin(), known.end(), s) == known.end())
      throw UsageError(
          fmt::format("--scene: invalid value '{}'; accepted: {}", s, fmt::join(known, ", ")));
  struct State {
    CollideFlags flags;
    std::vector<std::pair<std::string, std::vector<std::string>>> axes;
    std::vector<Case> cases;
    Progress progress;
  };
  auto st = std::make_shared<State>();
  st->flags = f;
  st->axes = sweep_axes(f);
  const bool sweep = !st->axes.empty();
  if (sweep && !f.cut.empty())
    throw UsageError(
        fmt::format("--cut: invalid with --sweep '{}'; accepted: one of the two", f.sweep.front()));
  // A sweep is of the slab's tunnelling unless --scene says otherwise.
  const std::vector<std::string> scenes = !f.scenes.empty() ? f.scenes
                                          : sweep           ? std::vector<std::string>{"slab"}
                                                            : known;
  st->cases = collide_cases(scenes, f, st->axes);
  // A bad --set or --sweep value exits 2 here, before any job runs (the cut's slab too); a --cut
  // that cannot be written in the plan's prepare.
  std::vector<Case> checked = st->cases;
  if (!f.cut.empty() && std::find(scenes.begin(), scenes.end(), "slab") == scenes.end())
    checked.push_back({"slab", f.sets});
  for (const Case& c : checked) {
    try {
      check_collide_scene(c.scene, f.quick, c.sets);
    } catch (const InvalidParameter& e) {
      throw UsageError(fmt::format("{} (softbodies, scene {}): {}",
                                   sweep ? "--set/--sweep" : "--set", c.scene, e.what()));
    }
  }
  static constexpr const char* kMethods[] = {"naive", "consistent"};
  const std::vector<Piece> pieces = row_pieces(f.quick, sweep);
  const std::size_t per_row = pieces.size();
  Plan plan;
  plan.what = "collide";
  for (const Case& c : st->cases)
    for (const char* method : kMethods)
      for (const Piece& p : pieces)
        plan.jobs.push_back({piece_label(c.scene, method, p), piece_cost(c.scene, p, f.quick), {}});
  const std::size_t rows = plan.jobs.size() / per_row;
  if (!f.cut.empty()) plan.jobs.push_back({"collide slab cut", cut_cost(f.quick), {}});
  const std::size_t total = plan.jobs.size();
  plan.run = [st, pieces, rows, total](std::size_t i, const std::vector<const Bytes*>&) {
    const bool quick = st->flags.quick;
    if (i == rows * pieces.size()) {
      st->progress.step(total, "collide slab cut");
      return wire::encode(cut_json(collide_cut(quick, st->flags.sets)).dump(1));
    }
    const std::size_t row = i / pieces.size();
    const std::string& scene = st->cases[row / 2].scene;
    const auto& sets = st->cases[row / 2].sets;
    const char* method = kMethods[row % 2];
    const Piece& p = pieces[i % pieces.size()];
    st->progress.step(total, piece_label(scene, method, p));
    switch (p.kind) {
      case Piece::run:
        return wire::encode(collide_run(scene, method, quick, sets));
      case Piece::energy:
        return wire::encode(collide_energy_gain(scene, method, quick, sets, p.k));
      case Piece::cvode:
        break;
    }
    return wire::encode(collide_cvode(scene, method, quick, sets));
  };
  plan.prepare = [st] {
    if (!st->flags.cut.empty()) AtomicFile probe("--cut", st->flags.cut);  // writable, or exit 2
  };
  plan.finish = [st, pieces, rows](std::vector<JobResult>& results, const RunInfo&) {
    st->progress.done();
    throw_on_failure(results);
    std::vector<CollideRow> printed;
    for (std::size_t r = 0; r < rows; ++r) {
      const std::size_t first = r * pieces.size();
      CollideRow row = wire::decode<CollideRow>(results[first].bytes);
      if (pieces.size() > 1) {
        std::vector<EnergyGain> gains;
        for (std::size_t k = 1; k + 1 < pieces.size(); ++k)
          gains.push_back(wire::decode<EnergyGain>(results[first + k].bytes));
        complete_row(row, std::move(gains),
                     wire::decode<CvodeCount>(results[first + pieces.size() - 1].bytes));
      }
      printed.push_back(std::move(row));
    }
    if (!st->axes.empty()) return print_sweep(st->flags, st->axes, printed);
    if (!st->flags.cut.empty()) {
      AtomicFile cut("--cut", st->flags.cut);
      cut.stream() << wire::decode<std::string>(results[rows * pieces.size()].bytes) << "\n";
      cut.commit();
    }
    return print_collide(st->flags, printed);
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
  cmd->add_option("--cut", f->cut,
                  "Also write the slab's state of deepest penetration in the consistent run, cut "
                  "through the sphere, with both responses' forces on it, as JSON to this file");
  cmd->add_option("--sweep", f->sweep,
                  "NAME=V1,V2,...: run the scene (default slab) at every point of the grid of "
                  "these softbodies parameters (repeatable: the product), one velocity Verlet run "
                  "per point and method: flips, tunnelled points, deepest penetration");
  cmd->add_flag("--json", f->json, "Machine-readable output on stdout: {\"rows\": [...]}");
  return planned_action(cmd, [f] { return collide_plan(*f); });
}

}  // namespace odestudy::app
