// odestudy run: one problem, one integrator, fixed steps; prints the result (--json: as
// JSON) and optionally writes the trajectory as CSV.
#include <fmt/format.h>
#include <fmt/ostream.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>

#include "app/common.hpp"
#include "odestudy/analysis/norms.hpp"
#include "odestudy/analysis/run_summary.hpp"
#include "odestudy/problems/softbody/softbody.hpp"

namespace odestudy::app {

namespace {

// The largest --max-steps (and --every); the default cap of a run is kDefaultMaxSteps.
constexpr long kMaxSteps = 1'000'000'000;
constexpr long kDefaultMaxSteps = 100'000'000;

struct RunFlags {
  std::string problem, integrator, dt, steps, t_end, rtol, atol, trajectory, surface, every = "1",
                                                                                      max_steps;
  std::vector<std::string> sets, opts;
  bool json = false;
};

nlohmann::json vec_json(const Vec& v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json());
  return a;
}

// Column names of the state: for particles in 3D (a state y = [x; v]), positions
// particle-major first, then velocities; otherwise y0, y1, ... (the rotating field's copies).
std::vector<std::string> state_columns(const Problem& p, Eigen::Index size) {
  std::vector<std::string> names;
  const MechanicalSystem* m = p.mechanical();
  if (dynamic_cast<const MechanicalProblem*>(&p) != nullptr && m->dofs() % 3 == 0 &&
      2 * m->dofs() == size) {
    const char* axes[] = {"x", "y", "z"};
    for (const char* kind : {"", "v"})
      for (Eigen::Index i = 0; i < m->dofs(); ++i)
        names.push_back(fmt::format("{}{}{}", kind, axes[i % 3], i / 3));
  } else {
    for (Eigen::Index i = 0; i < size; ++i) names.push_back(fmt::format("y{}", i));
  }
  return names;
}

// The energy at the start and at the end; for a dissipative problem its change (the physical
// loss) and, where an exact solution gives the energy it should have, the error against that;
// for a conservative one the error against E_0 (analysis/run_summary.hpp).
double energy_change(const RunSummary& s) {
  return *s.energy_final - *s.energy_initial;
}

std::optional<double> energy_relative_change(const RunSummary& s) {
  if (!s.energy_relative) return std::nullopt;
  return energy_change(s) / std::abs(*s.energy_initial);
}

std::string_view energy_reference_name(const RunSummary& s) {
  if (!s.energy_reference) return "";
  return *s.energy_reference == EnergyReference::exact ? "exact" : "initial";
}

// What the method chose itself at init (solver=auto's solver), by option name.
nlohmann::json resolved_options_json(const Integrator& integrator) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [name, value] : integrator.resolved_options()) j[name] = value;
  return j;
}

nlohmann::json energy_json(const RunSummary& s) {
  return {
      {"initial", json_number(s.energy_initial)},
      {"final", json_number(s.energy_final)},
      {"dissipative", s.energy_dissipative},
      {"change", json_number(energy_change(s))},
      {"relative_change", json_number(energy_relative_change(s))},
      {"max_relative_error", json_number(s.energy_max_error)},
      {"against", s.energy_reference ? nlohmann::json(energy_reference_name(s)) : nlohmann::json()},
      {"normalization", s.energy_relative ? "relative to |E0|" : "absolute (E0 = 0)"},
  };
}

void print_energy(const RunSummary& s) {
  const char* norm = s.energy_relative ? "relative" : "absolute";
  if (!s.energy_dissipative) {
    fmt::print("  energy            {:.10g} -> {:.10g}, max {} error {:.3e}\n", *s.energy_initial,
               *s.energy_final, norm, s.energy_max_error.value_or(NAN));
    return;
  }
  // The dampers only take energy out: a gain is the method's, not the physics'.
  const auto relative = energy_relative_change(s);
  fmt::print("  energy            {:.10g} -> {:.10g}, change {} ({})\n", *s.energy_initial,
             *s.energy_final,
             relative ? fmt::format("{:+.4g} %", 100.0 * *relative)
                      : fmt::format("{:+.4g}", energy_change(s)),
             energy_change(s) <= 0.0
                 ? "damped: a physical loss"
                 : "damped, so the physics only loses energy: a numerical gain");
  if (s.energy_max_error)
    fmt::print("  energy error      max {} {:.3e}, against the exact solution's energy\n", norm,
               *s.energy_max_error);
}

// The memory a run needs, estimated from the parameters before anything of the problem's size
// is allocated: the problem's storage and the integrator's (registry entries' size and memory).
struct MemoryEstimate {
  double particles = 0.0, problem = 0.0, method = 0.0, jacobian_entries = 0.0;
  double total() const { return problem + method; }
};

std::optional<MemoryEstimate> estimate_memory(const RunFlags& f, const IntegratorEntry& entry,
                                              const Parameters& options) {
  const ProblemEntry* p = find_problem(f.problem);
  if (p == nullptr || !p->size) return std::nullopt;
  try {
    Parameters params(p->parameters);
    for (const auto& a : f.sets) {
      auto [key, value] = split_assignment(a);
      params.set(key, value);
    }
    const NetworkSize size = p->size(params);
    MemoryEstimate m{size.particles, size.problem_bytes(), 0.0, size.jacobian_entries()};
    if (entry.memory) m.method = entry.memory(size, options);
    return m;
  } catch (const InvalidParameter&) {
    return std::nullopt;  // reported with the flag when the problem or integrator is built
  }
}

// MemAvailable of /proc/meminfo in bytes: what can be allocated without swapping.
std::optional<double> available_memory() {
  std::ifstream in("/proc/meminfo");
  std::string key, unit;
  double kib = 0.0;
  while (in >> key >> kib >> unit)
    if (key == "MemAvailable:") return 1024.0 * kib;
  return std::nullopt;
}

void refuse_if_too_large(const RunFlags& f, const IntegratorEntry& entry,
                         const std::optional<MemoryEstimate>& m) {
  if (!m) return;
  const auto gb = [](double bytes) { return bytes / 1e9; };
  const std::string what = fmt::format(
      "{} with {}: an estimated {:.3g} GB ({:.3g} GB for {:.4g} particles, {:.3g} GB "
      "for the integrator)",
      f.problem, entry.info.name, gb(m->total()), gb(m->problem), m->particles, gb(m->method));
  const auto available = available_memory();
  if (available && m->total() > *available)
    throw UsageError(
        fmt::format("--set: {} exceeds the {:.3g} GB this machine has available (MemAvailable, "
                    "/proc/meminfo); accepted: a smaller size",
                    what, gb(*available)));
  // Sparse matrices are indexed by int.
  if (m->jacobian_entries > static_cast<double>(std::numeric_limits<int>::max()))
    throw UsageError(fmt::format(
        "--set: {}; its stiffness matrix's {:.3g} entries exceed the 32-bit indices of the "
        "sparse matrices",
        what, m->jacobian_entries));
}

int run(const RunFlags& f) {
  const IntegratorEntry& entry = integrator_from_flag(f.integrator);
  const Parameters options = integrator_options(entry, f.opts, f.rtol, f.atol);
  const auto memory = estimate_memory(f, entry, options);
  refuse_if_too_large(f, entry, memory);
  auto problem = problem_from_flags(f.problem, f.sets);
  std::unique_ptr<Integrator> integrator;
  try {
    integrator = entry.make(options);
  } catch (const InvalidParameter& e) {  // a combination of options rejected as a whole
    throw UsageError(fmt::format("--opt ({}): {}", entry.info.name, e.what()));
  }
  if (auto why = integrator->not_applicable(*problem)) {
    throw UsageError(fmt::format("--integrator: {} does not apply to {}: {}", entry.info.name,
                                 problem->name(), *why));
  }

  RunSpec spec;
  spec.t_end = f.t_end.empty()
                   ? problem->default_t_end()
                   : parse_flag("--t-end", f.t_end, ParameterSpec::positive("t-end", 1, ""));
  const bool adaptive = entry.info.adaptive;
  if (!f.dt.empty() && !f.steps.empty()) throw UsageError("give exactly one of --dt and --steps");
  // A fixed-step method needs its step; an adaptive one chooses its own, and without --dt or
  // --steps it reports the state at t_end only (one output interval).
  if (f.dt.empty() && f.steps.empty() && !adaptive)
    throw UsageError(fmt::format(
        "--dt or --steps: {} takes fixed steps; give the step size (--dt H, with (t_end - t0)/H "
        "an integer) or their number (--steps N)",
        entry.info.name));
  const long max_steps =
      f.max_steps.empty()
          ? kDefaultMaxSteps
          : static_cast<long>(parse_flag(
                "--max-steps", f.max_steps,
                ParameterSpec::integer("max-steps", kDefaultMaxSteps, 1, kMaxSteps, "")));
  if (!f.steps.empty()) {
    spec.steps = static_cast<long>(
        parse_flag("--steps", f.steps, ParameterSpec::integer("steps", 1, 1, kMaxSteps, "")));
    if (spec.steps > max_steps)
      throw UsageError(
          fmt::format("--steps: {} steps exceed --max-steps {}", spec.steps, max_steps));
  } else if (!f.dt.empty()) {
    const double h = parse_flag("--dt", f.dt, ParameterSpec::positive("dt", 1, ""));
    const double ratio = (spec.t_end - spec.t0) / h;
    if (std::isfinite(ratio) && ratio > static_cast<double>(max_steps) + 0.5)
      throw UsageError(
          fmt::format("--dt: (t_end - t0)/h = {:g} steps exceed --max-steps {}", ratio, max_steps));
    StepCount n = steps_for(spec.t0, spec.t_end, h, kMaxSteps);
    if (!n.error.empty())
      throw UsageError(fmt::format("--dt: invalid value '{}': {}", f.dt, n.error));
    spec.steps = n.steps;
  } else {
    spec.steps = 1;
  }
  const long every = static_cast<long>(
      parse_flag("--every", f.every, ParameterSpec::integer("every", 1, 1, kMaxSteps, "")));

  std::unique_ptr<AtomicFile> csv;
  const bool with_energy = problem->energy(problem->initial_state()).has_value();
  if (!f.trajectory.empty()) {
    csv = std::make_unique<AtomicFile>("--trajectory", f.trajectory);
    csv->stream() << "t,"
                  << fmt::format(
                         "{}",
                         fmt::join(state_columns(*problem, problem->initial_state().size()), ","))
                  << (with_energy ? ",energy" : "") << "\n";
  }
  // --surface FILE: the embedded surface x_s = sum w_k x_k of a soft body, one row per frame
  // of --trajectory (t, then x, y, z of every surface vertex in the surface's vertex order:
  // t,x0,y0,z0,x1,...), and beside it, written once, its triangles FILE.triangles.csv
  // (surface_triangles_path): the header a,b,c and one row per triangle, 0-based indices of
  // the vertices k of the columns xk,yk,zk, counter-clockwise seen from outside (outward
  // normals, the enclosed volume positive), so that a viewer builds an indexed mesh (three.js:
  // a BufferGeometry's index, the frames its positions) from the two files alone. Both are
  // committed together once the run has ended: complete, or (on a failure) absent.
  const auto* body = dynamic_cast<const SoftBody*>(problem.get());
  std::unique_ptr<AtomicFile> surface_csv, triangles_csv;
  Vec surface;
  if (!f.surface.empty()) {
    if (body == nullptr)
      throw UsageError(fmt::format(
          "--surface: invalid for problem {}: only softbody has an embedded surface", f.problem));
    surface_csv = std::make_unique<AtomicFile>("--surface", f.surface);
    triangles_csv = std::make_unique<AtomicFile>("--surface", surface_triangles_path(f.surface));
    auto& tri = triangles_csv->stream();
    tri << "a,b,c\n";
    for (const auto& t : body->tet_mesh().surface.triangles)
      tri << t[0] << ',' << t[1] << ',' << t[2] << '\n';
    auto& out = surface_csv->stream();
    out << 't';
    for (Eigen::Index k = 0; k < body->surface_vertices(); ++k)
      out << fmt::format(",x{0},y{0},z{0}", k);
    out << '\n';
    surface.resize(3 * body->surface_vertices());
  }
  Observer write_row;
  if (csv || surface_csv) {
    write_row = [&](long k, double t, const Vec& y) {
      if (k % every != 0 && k != spec.steps) return;
      if (csv) {
        auto& out = csv->stream();
        out << t;
        for (double v : y) out << ',' << v;
        if (with_energy) out << ',' << *problem->energy(y);
        out << '\n';
      }
      if (surface_csv) {
        body->surface_positions(y, surface);
        auto& out = surface_csv->stream();
        out << t;
        for (double v : surface) out << ',' << v;
        out << '\n';
      }
    };
  }
  RunSummary s = run_with_summary(*problem, *integrator, spec, write_row);
  if (csv) csv->commit();
  if (surface_csv) {
    // The pair appears together: the frames are renamed into place only once the triangles
    // are, and the triangles are taken back if the frames cannot be.
    triangles_csv->commit();
    try {
      surface_csv->commit();
    } catch (...) {
      std::remove(surface_triangles_path(f.surface).c_str());
      throw;
    }
  }

  const RunResult& r = s.result;
  nlohmann::json j = {
      {"problem", problem->name()},
      {"integrator", entry.info.name},
      {"parameters", parameters_json(problem->parameters())},
      {"options", parameters_json(options)},
      {"resolved_options", resolved_options_json(*integrator)},
      {"dt", spec.h()},
      {"t_end", spec.t_end},
      {"steps", spec.steps},
      {"steps_done", r.steps_done},
      {"rhs_evals", r.evals.rhs},
      {"jacobian_evals", r.evals.jacobian},
      {"newton_iterations", r.totals.newton_iterations},
      {"line_search_backtracks", r.totals.line_search_backtracks},
      {"linear_solves", r.totals.linear_solves},
      {"linear_iterations", r.totals.linear_iterations},
      {"factorizations", r.totals.factorizations},
      {"solver_fallbacks", r.totals.solver_fallbacks},
      {"constraint_iterations", r.totals.constraint_iterations},
      {"status", run_status_name(r.status)},
      {"message", r.message},
      {"diverged_at", r.diverged_step
                          ? nlohmann::json{{"step", *r.diverged_step}, {"t", r.diverged_t}}
                          : nlohmann::json()},
      {"initial_state", vec_json(s.initial_state)},
      {"final_state", vec_json(r.y_final)},
      {"error", s.error_max ? nlohmann::json{{"final", json_number(s.error_final)},
                                             {"max", json_number(s.error_max)},
                                             {"norm", kErrorNormName},
                                             {"against", "exact"}}
                            : nlohmann::json()},
      {"energy", s.energy_initial ? energy_json(s) : nlohmann::json()},
      {"momentum_max_drift", json_number(s.momentum_max_drift)},
      {"max_penetration", json_number(s.max_penetration)},
      {"penetration_limit", json_number(s.penetration_limit)},
      {"deep_penetration", s.deep_penetration},
      {"constraint_violation_max", r.totals.constraint_iterations > 0
                                       ? nlohmann::json(r.totals.constraint_violation)
                                       : nlohmann::json()},
      {"work_counters", work_counters_json(r.work)},
      {"wall_seconds", r.wall_seconds},
      {"memory_estimate_bytes",
       memory ? nlohmann::json{{"problem", memory->problem}, {"integrator", memory->method}}
              : nlohmann::json()},
  };
  if (f.json) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  if (adaptive) {
    fmt::print(
        "{} on {}: {} output interval{} of {:g} to t = {:g} (adaptive: it chooses its own "
        "steps)\n",
        entry.info.name, problem->name(), spec.steps, spec.steps == 1 ? "" : "s", spec.h(),
        spec.t_end);
  } else {
    fmt::print("{} on {}: {} steps of h = {:g} to t = {:g}\n", entry.info.name, problem->name(),
               spec.steps, spec.h(), spec.t_end);
  }
  fmt::print("  status            {}{}\n", run_status_name(r.status),
             r.message.empty() ? "" : " (" + r.message + ")");
  for (const auto& [name, value] : integrator->resolved_options())
    fmt::print("  {:<17} {} (asked for: {})\n", name, value,
               options.has(name) ? options.text(name) : "-");
  // An adaptive method's evaluations a step are its own business: they are not per interval.
  fmt::print("  rhs evaluations   {}{}\n", r.evals.rhs,
             adaptive ? ""
                      : fmt::format(" ({:.3g} a step)",
                                    static_cast<double>(r.evals.rhs) /
                                        static_cast<double>(std::max(1L, r.steps_done))));
  if (r.evals.jacobian) fmt::print("  jacobians         {}\n", r.evals.jacobian);
  if (r.totals.newton_iterations)
    fmt::print("  newton iterations {}\n", r.totals.newton_iterations);
  if (r.totals.line_search_backtracks)
    fmt::print("  line search       {} backtracks\n", r.totals.line_search_backtracks);
  if (r.totals.linear_iterations)
    fmt::print("  linear iterations {}\n", r.totals.linear_iterations);
  if (r.totals.factorizations) fmt::print("  factorizations    {}\n", r.totals.factorizations);
  if (r.totals.solver_fallbacks)
    fmt::print("  solver fallbacks  {} (iterative solves redone directly)\n",
               r.totals.solver_fallbacks);
  if (s.error_max)
    fmt::print("  error vs exact    final {:.3e}, max {:.3e} ({})\n", s.error_final.value_or(NAN),
               *s.error_max, kErrorNormName);
  if (s.energy_initial) print_energy(s);
  if (s.momentum_max_drift) fmt::print("  momentum drift    {:.3e}\n", *s.momentum_max_drift);
  if (s.max_penetration)
    fmt::print("  deepest penetration into the obstacle {:.3e} m{}\n", *s.max_penetration,
               s.deep_penetration ? fmt::format(", deeper than the limit {:.3g} m",
                                                s.penetration_limit.value_or(NAN))
                                  : "");
  if (r.totals.constraint_iterations)
    fmt::print("  constraint violation after projection, max {:.3e}\n",
               r.totals.constraint_violation);
  for (const WorkCounter& c : r.work) fmt::print("  {:<32} {:.6g}\n", c.name, c.value);
  fmt::print("  wall time         {:.3g} s\n", r.wall_seconds);
  return 0;
}

}  // namespace

Action add_run(CLI::App& app) {
  auto* cmd = app.add_subcommand("run", "Integrate one problem with one integrator");
  auto f = std::make_shared<RunFlags>();
  cmd->add_option("--problem", f->problem, "Problem name (see `odestudy list`)")->required();
  cmd->add_option("--integrator", f->integrator, "Integrator name")->required();
  cmd->add_option("--dt", f->dt,
                  "Step size h; (t_end - t0)/h must be an integer (adaptive integrators: the "
                  "output interval)");
  cmd->add_option("--steps", f->steps,
                  "Number of steps (instead of --dt); adaptive integrators: of output intervals, "
                  "default 1 (the state at t_end only)");
  cmd->add_option("--max-steps", f->max_steps,
                  fmt::format("Reject a run of more steps than this (default {}, at most {})",
                              kDefaultMaxSteps, kMaxSteps));
  cmd->add_option("--t-end", f->t_end, "End time (default: the problem's)");
  cmd->add_option("--set", f->sets, "Problem parameter name=value (repeatable)");
  cmd->add_option("--opt", f->opts, "Integrator option name=value (repeatable)");
  cmd->add_option("--rtol", f->rtol, "Relative tolerance (adaptive integrators)");
  cmd->add_option("--atol", f->atol, "Absolute tolerance (adaptive integrators)");
  cmd->add_option("--trajectory", f->trajectory,
                  "Write t, the state (positions particle-major, then velocities) and the energy "
                  "(where defined) as CSV");
  cmd->add_option("--surface", f->surface,
                  "softbody: write t and the embedded surface's vertices (x0,y0,z0,x1,...) per "
                  "frame as CSV, the frames of --trajectory, and its triangles (a,b,c, 0-based, "
                  "outward) once to FILE.triangles.csv beside it");
  cmd->add_option("--every", f->every,
                  "With --trajectory or --surface: write every K-th step (and the last)");
  cmd->add_flag("--json", f->json, "Machine-readable output on stdout");
  return [f]() { return run(*f); };
}

}  // namespace odestudy::app
