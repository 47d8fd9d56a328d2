// odestudy convergence: the convergence-order audit of every (problem, integrator) pair.
#include <fmt/format.h>

#include <iostream>

#include "app/common.hpp"
#include "app/job_costs.hpp"
#include "app/jobs.hpp"
#include "app/wire.hpp"
#include "odestudy/analysis/convergence.hpp"
#include "odestudy/analysis/norms.hpp"

namespace odestudy::app {

template <>
struct wire::Fields<EvalCounters> {
  template <class Io>
  static void apply(Io& io, EvalCounters& c) {
    io(c.rhs, c.jacobian);
  }
};

template <>
struct wire::Fields<AuditReference> {
  template <class Io>
  static void apply(Io& io, AuditReference& a) {
    Reference& r = a.ref;
    io(a.t_end, a.times, r.times, r.states, r.source, r.rtol, r.floor, r.floor_method,
       r.exact_error, r.cost);
  }
};

template <>
struct wire::Fields<ConvergencePoint> {
  template <class Io>
  static void apply(Io& io, ConvergencePoint& p) {
    io(p.steps, p.dt, p.rtol, p.status, p.error_final, p.error_max, p.rhs_evals, p.used,
       p.used_final, p.note);
  }
};

template <>
struct wire::Fields<ConvergenceRow> {
  template <class Io>
  static void apply(Io& io, ConvergenceRow& r) {
    io(r.problem, r.integrator, r.status, r.reason, r.axis, r.expected_order, r.observed_order,
       r.observed_order_max, r.verdict, r.reference, r.reference_floor, r.points);
  }
};

namespace {

// The static cost estimate of a job [s] (app/job_costs.hpp; method nullptr: the reference,
// a tenth of a pair); each refinement fewer halves the steps.
double convergence_cost(const Problem& p, const IntegratorEntry* m, const ConvergenceOptions& o) {
  return problem_scale("convergence", p.name()) * (m != nullptr ? method_factor(*m) : 0.1) *
         std::ldexp(1.0, o.refinements - ConvergenceOptions{}.refinements);
}

struct ConvergenceFlags {
  std::vector<std::string> problems, integrators, sets, opts;
  std::string csv, t_end;
  bool json = false, quick = false, local = false;
};

// The options of each selected method: --opt applies to the methods that have the option; an
// option none of them has is an error, as is a value the method rejects.
std::vector<Parameters> method_options(const std::vector<const IntegratorEntry*>& methods,
                                       const std::vector<std::string>& opts) {
  std::vector<Parameters> options;
  std::vector<bool> used(opts.size(), false);
  for (const IntegratorEntry* m : methods) {
    std::vector<std::string> mine;
    for (std::size_t i = 0; i < opts.size(); ++i) {
      std::string key;
      try {
        key = split_assignment(opts[i]).first;
      } catch (const InvalidParameter& e) {
        throw UsageError(fmt::format("--opt: {}", e.what()));
      }
      if (Parameters(m->options).has(key)) {
        mine.push_back(opts[i]);
        used[i] = true;
      }
    }
    options.push_back(integrator_options(*m, mine, "", ""));
  }
  for (std::size_t i = 0; i < opts.size(); ++i)
    if (!used[i])
      throw UsageError(fmt::format("--opt: no selected integrator has an option '{}'",
                                   split_assignment(opts[i]).first));
  return options;
}

nlohmann::json row_json(const ConvergenceRow& r) {
  auto opt = [](const auto& v) { return v ? nlohmann::json(*v) : nlohmann::json(); };
  nlohmann::json points = nlohmann::json::array();
  for (const auto& p : r.points) {
    nlohmann::json pt = {
        {"error", std::isfinite(p.error_final) ? nlohmann::json(p.error_final) : nlohmann::json()},
        {"error_max", std::isfinite(p.error_max) ? nlohmann::json(p.error_max) : nlohmann::json()},
        {"rhs_evals", p.rhs_evals},
        {"status", run_status_name(p.status)},
        {"used", p.used},
        {"used_final", p.used_final},
        {"note", p.note}};
    if (r.axis == "rtol") {
      pt["rtol"] = p.rtol;
    } else {
      pt["dt"] = p.dt;
      pt["steps"] = p.steps;
    }
    points.push_back(pt);
  }
  return {{"problem", r.problem},
          {"integrator", r.integrator},
          {"status", r.status},
          {"reason", r.reason},
          {"axis", r.axis},
          {"expected_order", opt(r.expected_order)},
          {"observed_order", opt(r.observed_order)},
          {"observed_order_max", opt(r.observed_order_max)},
          {"verdict", r.verdict},
          {"reference", r.reference},
          {"reference_floor", r.reference_floor},
          {"points", points}};
}

std::string order_text(const std::optional<double>& v) {
  return v ? fmt::format("{:.3f}", *v) : std::string("-");
}

// The problems selected by --problem with the --set assignments that apply to each.
std::vector<std::unique_ptr<Problem>> selected_problems(const ConvergenceFlags& f) {
  std::vector<std::string> problems = f.problems.empty() ? problem_names() : f.problems;
  // --set applies to each selected problem that has the parameter; one no problem has is an error.
  std::vector<std::unique_ptr<Problem>> instances;
  for (const auto& name : problems) {
    if (find_problem(name) == nullptr) problem_from_flags(name, {});  // throws the message
    // The entry's audit defaults (a small cloth) first, so that the user's --set wins.
    std::vector<std::string> mine = find_problem(name)->audit_parameters;
    for (const auto& s : f.sets) {
      std::pair<std::string, std::string> kv;
      try {
        kv = split_assignment(s);
      } catch (const InvalidParameter& e) {
        throw UsageError(fmt::format("--set: {}", e.what()));
      }
      if (Parameters(find_problem(name)->parameters).has(kv.first)) mine.push_back(s);
    }
    instances.push_back(problem_from_flags(name, mine));
  }
  for (const auto& s : f.sets) {
    const std::string key = split_assignment(s).first;
    bool used = false;
    for (const auto& p : instances) used = used || p->parameters().has(key);
    if (!used)
      throw UsageError(fmt::format("--set: no selected problem has a parameter '{}'", key));
  }
  return instances;
}

int print_convergence(const ConvergenceFlags& f, const ConvergenceOptions& o,
                      const std::vector<ConvergenceRow>& rows, const nlohmann::json& references) {
  if (!f.csv.empty()) {
    AtomicFile csv("--csv", f.csv);
    auto& out = csv.stream();
    out << "problem,integrator,status,axis,step_or_rtol,steps,error,error_max,rhs_evals,used,"
           "expected_order,observed_order\n";
    for (const auto& r : rows)
      for (const auto& pt : r.points)
        out << r.problem << ',' << r.integrator << ',' << run_status_name(pt.status) << ','
            << r.axis << ',' << (r.axis == "rtol" ? pt.rtol : pt.dt) << ',' << pt.steps << ','
            << pt.error_final << ',' << pt.error_max << ',' << pt.rhs_evals << ','
            << (pt.used ? 1 : 0) << ','
            << (r.expected_order ? std::to_string(*r.expected_order) : "") << ','
            << order_text(r.observed_order) << '\n';
    csv.commit();
  }
  if (f.json) {
    nlohmann::json out = {
        {"norm", kErrorNormName},
        {"error", o.local ? "local: one step of h from the initial state, against the reference "
                            "at t = h; expected order p + 1"
                          : "global: N = T/h steps over [0, T]"},
        {"options", f.opts},
        {"asymptotic_range", fmt::format("error <= {:g} and error >= {:g} x max(reference floor, "
                                         "N eps); the verdict uses observed_order_max",
                                         o.max_error, o.floor_factor)},
        {"tolerance", o.tolerance},
        {"references", references},
        {"rows", nlohmann::json::array()}};
    for (const auto& r : rows) out["rows"].push_back(row_json(r));
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  fmt::print("Convergence-order audit{}. Error norm: {}.\n",
             o.local ? " of the local error (one step from the initial state; expected p + 1)" : "",
             kErrorNormName);
  fmt::print(
      "Order = least-squares slope of log(error) vs log(h) over points with error "
      "<= {:g} and >= {:g} x floor; 'observed' uses the error at T, 'obs(max)' the max "
      "over samples, which decides the verdict: |obs(max) - expected| <= {:g}.\n",
      o.max_error, o.floor_factor, o.tolerance);
  for (const auto& r : references)
    fmt::print("Reference for {}: {} (floor {:.1e}, {})\n", r["problem"].get<std::string>(),
               r["source"].get<std::string>(), r["floor"].get<double>(),
               r["floor_method"].get<std::string>());
  fmt::print("\n{:<18} {:<18} {:>8} {:>9} {:>9}  {:<12} {}\n", "problem", "integrator", "expected",
             "observed", "obs(max)", "verdict", "note");
  int disagreements = 0;
  for (const auto& r : rows) {
    if (r.verdict == "disagrees") ++disagreements;
    const std::string expected = r.axis == "rtol"   ? "(rtol)"
                                 : r.expected_order ? std::to_string(*r.expected_order)
                                                    : "-";
    const std::string verdict = r.status == "n/a" ? "n/a" : r.verdict;
    fmt::print("{:<18} {:<18} {:>8} {:>9} {:>9}  {:<12} {}\n", r.problem, r.integrator, expected,
               order_text(r.observed_order), order_text(r.observed_order_max), verdict, r.reason);
  }
  fmt::print("\n{} rows, {} disagree with theory.\n", rows.size(), disagreements);
  // The points a run did not finish: left out of the fits, listed so that the gap shows.
  bool header = false;
  for (const auto& r : rows)
    for (const auto& pt : r.points) {
      if (pt.status == RunStatus::ok) continue;
      if (!header) fmt::print("\nRuns that did not finish (left out of the fits):\n");
      header = true;
      const std::string at =
          r.axis == "rtol" ? fmt::format("rtol = {:g}", pt.rtol) : fmt::format("h = {:g}", pt.dt);
      fmt::print("  {} on {}, {}: {}: {}\n", r.integrator, r.problem, at,
                 run_status_name(pt.status), pt.note);
    }
  return 0;
}

// Per problem, one job for its reference and one per integrator that reads it.
Plan convergence_plan(const ConvergenceFlags& f) {
  struct State {
    ConvergenceFlags flags;
    std::vector<std::unique_ptr<Problem>> problems;
    std::vector<const IntegratorEntry*> methods;
    std::vector<Parameters> method_options;  // --opt per method
    ConvergenceOptions options;
    double t_end = 0.0;
  };
  auto st = std::make_shared<State>();
  st->flags = f;
  st->problems = selected_problems(f);
  if (f.integrators.empty()) {
    for (const auto& e : integrator_registry()) st->methods.push_back(&e);
  } else {
    for (const auto& name : f.integrators) st->methods.push_back(&integrator_from_flag(name));
  }
  st->method_options = method_options(st->methods, f.opts);
  if (f.quick) st->options.refinements = 8;
  st->options.local = f.local;
  st->t_end = f.t_end.empty()
                  ? 0.0
                  : parse_flag("--t-end", f.t_end, ParameterSpec::positive("t-end", 1, ""));
  auto options_for = [st](const Problem& p) {
    ConvergenceOptions o = st->options;
    o.t_end = st->t_end > 0.0 ? st->t_end : find_problem(p.name())->audit_t_end;
    return o;
  };
  // Job k of a problem: 0 its reference, 1 + m the m-th integrator.
  const std::size_t per_problem = 1 + st->methods.size();
  Plan plan;
  plan.what = "convergence";
  for (std::size_t k = 0; k < st->problems.size(); ++k) {
    const Problem& p = *st->problems[k];
    const std::size_t ref = plan.jobs.size();
    plan.jobs.push_back({fmt::format("convergence {} reference", p.name()),
                         convergence_cost(p, nullptr, st->options),
                         {}});
    for (const IntegratorEntry* m : st->methods)
      plan.jobs.push_back({fmt::format("convergence {} {}", p.name(), m->info.name),
                           convergence_cost(p, m, st->options),
                           {ref}});
  }
  plan.run = [st, per_problem, options_for](std::size_t i, const std::vector<const Bytes*>& needs) {
    const Problem& p = *st->problems[i / per_problem];
    const ConvergenceOptions o = options_for(p);
    if (i % per_problem == 0) return wire::encode(audit_reference(p, o));
    const auto ref = wire::decode<AuditReference>(*needs.front());
    const std::size_t m = i % per_problem - 1;
    return wire::encode(audit_convergence(p, *st->methods[m], st->method_options[m], ref, o));
  };
  plan.prepare = [st] {
    if (!st->flags.csv.empty()) AtomicFile probe("--csv", st->flags.csv);  // writable, or exit 2
  };
  plan.finish = [st, per_problem](std::vector<JobResult>& results, const RunInfo&) {
    throw_on_failure(results);
    std::vector<ConvergenceRow> rows;
    nlohmann::json references = nlohmann::json::array();
    for (std::size_t i = 0; i < results.size(); ++i) {
      if (i % per_problem != 0) {
        rows.push_back(wire::decode<ConvergenceRow>(results[i].bytes));
        continue;
      }
      const Problem& p = *st->problems[i / per_problem];
      const auto ref = wire::decode<AuditReference>(results[i].bytes);
      references.push_back({{"problem", p.name()},
                            {"source", ref.ref.source},
                            {"rtol", ref.ref.rtol},
                            {"floor", ref.ref.floor},
                            {"floor_method", ref.ref.floor_method},
                            {"t_end", ref.t_end},
                            {"parameters", parameters_json(p.parameters())}});
    }
    return print_convergence(st->flags, st->options, rows, references);
  };
  return plan;
}

}  // namespace

Action add_convergence(CLI::App& app) {
  auto* cmd = app.add_subcommand("convergence", "Audit the observed convergence orders");
  auto f = std::make_shared<ConvergenceFlags>();
  cmd->add_option("--problem", f->problems, "Problem (repeatable; default: all)");
  cmd->add_option("--integrator", f->integrators, "Integrator (repeatable; default: all)");
  cmd->add_option("--set", f->sets, "Problem parameter name=value for the problems that have it");
  cmd->add_option("--opt", f->opts,
                  "Integrator option name=value for the integrators that have it (repeatable)");
  cmd->add_option("--t-end", f->t_end, "End time of every run (default: per problem)");
  cmd->add_flag("--local", f->local,
                "Audit the local error: one step of each h = T/N from the initial state "
                "(expected order p + 1)");
  cmd->add_option("--csv", f->csv, "Also write every point as CSV to this file");
  cmd->add_flag("--quick", f->quick, "Fewer refinements (8 instead of 11)");
  cmd->add_flag("--json", f->json, "Machine-readable output on stdout");
  return planned_action(cmd, [f] { return convergence_plan(*f); });
}

}  // namespace odestudy::app
