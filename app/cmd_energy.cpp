// odestudy energy: energy drift and numerical damping of every integrator on long runs of the
// undamped problems, and the constraint relaxation of verlet-constrained on the cloth.
#include <fmt/format.h>

#include <cmath>
#include <iostream>

#include "app/job_costs.hpp"
#include "app/jobs.hpp"
#include "app/sweep_support.hpp"
#include "app/wire.hpp"
#include "odestudy/analysis/energy.hpp"

namespace odestudy::app {

template <>
struct wire::Fields<EnergyRow> {
  template <class Io>
  static void apply(Io& io, EnergyRow& r) {
    io(r.problem, r.integrator, r.status, r.reason, r.dt, r.t_end, r.omega_h, r.steps,
       r.max_relative_error, r.drift_rate, r.behaviour, r.damping_ratio, r.damping_ratio_theory,
       r.frequency_ratio, r.frequency_ratio_theory, r.normalization, r.series);
  }
};

template <>
struct wire::Fields<EnergyOrder> {
  template <class Io>
  static void apply(Io& io, EnergyOrder& o) {
    io(o.problem, o.integrator, o.observed, o.expected, o.dts, o.note);
  }
};

template <>
struct wire::Fields<ConstraintRow> {
  template <class Io>
  static void apply(Io& io, ConstraintRow& c) {
    io(c.iterations, c.dt, c.t_end, c.status, c.max_violation, c.final_violation);
  }
};

template <>
struct wire::Fields<EnergyReport> {
  template <class Io>
  static void apply(Io& io, EnergyReport& r) {
    io(r.rows, r.orders, r.constraints, r.constraints_note);
  }
};

namespace {

// The static cost estimate of a job [s] (app/job_costs.hpp); --quick runs a tenth as long.
double energy_cost(const std::string& problem, const IntegratorEntry& m, bool quick) {
  return problem_scale("energy", problem) * method_factor(m) * (quick ? 0.1 : 1.0);
}

constexpr long kMaxSteps = 1'000'000'000;

struct EnergyFlags {
  std::vector<std::string> problems, integrators;
  std::string dt, t_end;
  bool json = false, quick = false;
};

std::string text(const std::optional<double>& v, const char* format = "{:.3e}") {
  return v ? fmt::format(fmt::runtime(format), *v) : std::string("-");
}

// The problems that have an energy (all of them when none is named).
std::vector<std::string> energy_problems(const std::vector<std::string>& names) {
  std::vector<std::string> with_energy;
  for (const auto& e : problem_registry())
    if (energy_case(e.name)) with_energy.push_back(e.name);
  if (names.empty()) return with_energy;
  for (const auto& name : names) {
    if (find_problem(name) == nullptr || !energy_case(name))
      throw UsageError(
          fmt::format("--problem: {} '{}'; accepted: {}",
                      find_problem(name) ? "no energy invariant in" : "unknown problem", name,
                      fmt::join(with_energy, ", ")));
  }
  return names;
}

nlohmann::json row_json(const EnergyRow& r) {
  return {
      {"problem", r.problem},
      {"integrator", r.integrator},
      {"status", r.status},
      {"reason", r.reason},
      {"dt", r.dt},
      {"t_end", r.t_end},
      {"steps", r.steps},
      {"omega_h", r.omega_h},
      {"max_relative_error", json_number(r.max_relative_error)},
      {"drift_rate", json_number(r.drift_rate)},
      {"behaviour", r.behaviour ? nlohmann::json(behaviour_name(*r.behaviour)) : nlohmann::json()},
      {"damping_ratio", json_number(r.damping_ratio)},
      {"damping_ratio_theory", json_number(r.damping_ratio_theory)},
      {"frequency_ratio", json_number(r.frequency_ratio)},
      {"frequency_ratio_theory", json_number(r.frequency_ratio_theory)},
      {"normalization", r.normalization},
      {"series", r.series}};
}

// The options, checked.
EnergyOptions energy_options(const EnergyFlags& f) {
  EnergyOptions options;
  options.quick = f.quick;
  if (!f.dt.empty()) options.dt = parse_flag("--dt", f.dt, ParameterSpec::positive("dt", 1, ""));
  if (!f.t_end.empty())
    options.t_end = parse_flag("--t-end", f.t_end, ParameterSpec::positive("t-end", 1, ""));
  if (options.dt && options.t_end) {
    const StepCount n = steps_for(0.0, *options.t_end, *options.dt, kMaxSteps);
    if (!n.error.empty())
      throw UsageError(
          fmt::format("--dt: invalid value '{}' with --t-end {}: {}", f.dt, f.t_end, n.error));
  }
  return options;
}

int print_energy(const EnergyFlags& f, const EnergyReport& report) {
  if (f.json) {
    nlohmann::json out = {
        {"rows", nlohmann::json::array()},
        {"orders", nlohmann::json::array()},
        {"constraints", {{"note", report.constraints_note}, {"rows", nlohmann::json::array()}}},
        {"criteria",
         {{"relative_error", "(E - E0) / |E0|, or / peak kinetic energy when E0 = 0"},
          {"drift_rate", "least-squares slope of the relative error against t [1/s]"},
          {"behaviour",
           "growing/decaying when the mean error of the last quarter differs from that of the "
           "first quarter by more than the last quarter's spread and 10 N eps; else bounded"},
          {"damping_ratio",
           "zeta = -ln|lambda| / |ln lambda| of the fastest mode, lambda fitted to its modal "
           "velocity on a run with kd = 0, g = 0, spin = 0"}}}};
    for (const auto& r : report.rows) out["rows"].push_back(row_json(r));
    for (const auto& o : report.orders)
      out["orders"].push_back({{"problem", o.problem},
                               {"integrator", o.integrator},
                               {"observed", json_number(o.observed)},
                               {"expected", o.expected},
                               {"dts", o.dts},
                               {"note", o.note}});
    for (const auto& c : report.constraints)
      out["constraints"]["rows"].push_back({{"iterations", c.iterations},
                                            {"dt", c.dt},
                                            {"t_end", c.t_end},
                                            {"status", c.status},
                                            {"max_violation", json_number(c.max_violation)},
                                            {"final_violation", json_number(c.final_violation)}});
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  fmt::print(
      "Energy error e = (E - E0)/|E0| (peak kinetic energy when E0 = 0) on the undamped "
      "problems; zeta: damping ratio added to the fastest mode.\n\n");
  fmt::print("{:<15} {:<18} {:>10} {:>10} {:>6} {:>10} {:>11} {:<9} {:>10} {:>10}  {}\n", "problem",
             "integrator", "dt", "t_end", "w*h", "max |e|", "drift [1/s]", "behaviour", "zeta",
             "zeta th.", "note");
  for (const auto& r : report.rows) {
    fmt::print("{:<15} {:<18} {:>10.4g} {:>10.4g} {:>6.3g} {:>10} {:>11} {:<9} {:>10} {:>10}  {}\n",
               r.problem, r.integrator, r.dt, r.t_end, r.omega_h, text(r.max_relative_error),
               text(r.drift_rate, "{:.2e}"),
               r.behaviour ? behaviour_name(*r.behaviour) : std::string_view(r.status),
               text(r.damping_ratio, "{:.3e}"), text(r.damping_ratio_theory, "{:.3e}"), r.reason);
  }
  fmt::print("\nOrder of max |e| in dt (methods whose error stays bounded):\n");
  for (const auto& o : report.orders)
    fmt::print("  {:<15} {:<18} observed {:>6}  expected {}  {}\n", o.problem, o.integrator,
               text(o.observed, "{:.3f}"), o.expected, o.note);
  fmt::print("\nConstraint relaxation: {}\n", report.constraints_note);
  for (const auto& c : report.constraints)
    fmt::print("  {:>3} sweeps: max violation {:>10}, final {:>10} ({})\n", c.iterations,
               text(c.max_violation), text(c.final_violation), c.status);
  return 0;
}

// One job per (problem, integrator) pair: energy_report of that pair alone, whose rows, order
// fit and (for verlet-constrained on the cloth) constraint rows are the pair's share of the
// report of all pairs.
Plan energy_plan(const EnergyFlags& f) {
  struct State {
    EnergyFlags flags;
    std::vector<std::string> problems;
    std::vector<const IntegratorEntry*> methods;
    EnergyOptions options;
    Progress progress;
  };
  auto st = std::make_shared<State>();
  st->flags = f;
  st->options = energy_options(f);
  st->problems = energy_problems(f.problems);
  st->methods = selected_integrators(f.integrators);
  st->options.progress = [p = st.get()](const std::string& what) { p->progress.detail(what); };
  st->progress.step(1, "energy");
  Plan plan;
  plan.what = "energy";
  for (const std::string& problem : st->problems)
    for (const IntegratorEntry* m : st->methods)
      plan.jobs.push_back({fmt::format("energy {} {}", problem, m->info.name),
                           energy_cost(problem, *m, f.quick),
                           {}});
  plan.run = [st](std::size_t i, const std::vector<const Bytes*>&) {
    const std::size_t n = st->methods.size();
    return wire::encode(energy_report({st->problems[i / n]}, {st->methods[i % n]},
                                      !st->flags.integrators.empty(), st->options));
  };
  plan.finish = [st](std::vector<JobResult>& results, const RunInfo&) {
    st->progress.done();
    throw_on_failure(results);
    // With no pair at all, the report of none says so.
    EnergyReport all = results.empty() ? energy_report({}, {}, false, st->options) : EnergyReport{};
    for (const JobResult& r : results) {
      auto part = wire::decode<EnergyReport>(r.bytes);
      for (auto& row : part.rows) all.rows.push_back(std::move(row));
      for (auto& o : part.orders) all.orders.push_back(std::move(o));
      for (auto& c : part.constraints) all.constraints.push_back(c);
      // A pair's note is that of its constraint rows, or says that it has none.
      if (!part.constraints.empty() || all.constraints.empty())
        all.constraints_note = part.constraints_note;
    }
    return print_energy(st->flags, all);
  };
  return plan;
}

}  // namespace

Action add_energy(CLI::App& app) {
  auto* cmd = app.add_subcommand("energy", "Measure energy drift and numerical damping");
  auto f = std::make_shared<EnergyFlags>();
  cmd->add_option("--problem", f->problems, "Problem with an energy (repeatable; default: all)");
  cmd->add_option("--integrator", f->integrators,
                  "Integrator (repeatable; default: all, costly direct solvers on large "
                  "problems skipped)");
  cmd->add_option("--dt", f->dt, "One step size for every run (default: a sweep in omega h)");
  cmd->add_option("--t-end", f->t_end,
                  "End time of every run (default: 1e4 fastest periods, cloth: its t_end)");
  cmd->add_flag("--quick", f->quick, "Shorter runs");
  cmd->add_flag("--json", f->json, "Machine-readable output on stdout");
  return planned_action(cmd, [f] { return energy_plan(*f); });
}

}  // namespace odestudy::app
