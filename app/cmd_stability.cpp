// odestudy stability: linear stability limits measured from every integrator's step(), beside
// theory, on the linear test field, the oscillator and the lecture's problems.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "app/job_costs.hpp"
#include "app/jobs.hpp"
#include "app/sweep_support.hpp"
#include "app/wire.hpp"
#include "odestudy/analysis/stability.hpp"

namespace odestudy::app {

template <>
struct wire::Fields<StabilityRow> {
  template <class Io>
  static void apply(Io& io, StabilityRow& r) {
    io(r.test, r.integrator, r.quantity, r.measured, r.theory, r.unconditional,
       r.theory_unconditional, r.ratio, r.parameters, r.note);
  }
};

namespace {

// The static cost estimate of a job [s] (app/job_costs.hpp); --quick about a quarter.
double stability_cost(StabilityTest test, const IntegratorEntry& m, bool quick) {
  return problem_scale("stability", test_name(test)) * method_factor(m) * (quick ? 0.25 : 1.0);
}

struct StabilityFlags {
  std::vector<std::string> integrators, tests;
  bool json = false, quick = false;
};

nlohmann::json row_json(const StabilityRow& r) {
  nlohmann::json parameters = nlohmann::json::object();
  for (const auto& [name, value] : r.parameters) parameters[name] = value;
  return {{"test", r.test},
          {"integrator", r.integrator},
          {"quantity", r.quantity},
          {"measured", json_number(r.measured)},
          {"theory", json_number(r.theory)},
          {"unconditional", r.unconditional},
          {"theory_unconditional", r.theory_unconditional},
          {"ratio", json_number(r.ratio)},
          {"parameters", parameters},
          {"note", r.note}};
}

// An onset that never comes (oscillation, overshoot) reads "never"; a stability limit that
// never comes, "uncond.".
std::string value_text(const std::optional<double>& v, bool unconditional, const StabilityRow& r) {
  if (unconditional) return r.quantity.find("onset") != std::string::npos ? "never" : "uncond.";
  return v ? fmt::format("{:.10g}", *v) : std::string("-");
}

std::vector<StabilityTest> selected_tests(const std::vector<std::string>& names) {
  if (names.empty()) return all_tests();
  std::vector<StabilityTest> tests;
  for (const auto& name : names) {
    const auto t = parse_test(name);
    if (!t) {
      std::vector<std::string> accepted;
      for (StabilityTest a : all_tests()) accepted.emplace_back(test_name(a));
      throw UsageError(
          fmt::format("--test: unknown test '{}'; accepted: {}", name, fmt::join(accepted, ", ")));
    }
    tests.push_back(*t);
  }
  return tests;
}

int print_stability(const StabilityFlags& f, const std::vector<StabilityRow>& rows,
                    const nlohmann::json& regions) {
  if (f.json) {
    nlohmann::json out = {
        {"rows", nlohmann::json::array()},
        {"regions", regions},
        {"criteria",
         {{"amplification_margin", kAmplificationMargin},
          {"recurrence_margin", kRecurrenceMargin},
          {"probe_bound", kUnconditionalProbe},
          {"region",
           "|R(z)| = 1 on rays from z = -1 up to |z + 1| = 6, every crossing bisected"}}}};
    for (const auto& r : rows) out["rows"].push_back(row_json(r));
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  fmt::print(
      "Stability measured from each integrator's step(), beside theory. Stable: |R| <= 1 + "
      "{:g} (one step), Jury's test to {:g} (oscillator map); 'uncond.': no instability up "
      "to {:g}.\n",
      kAmplificationMargin, kRecurrenceMargin, kUnconditionalProbe);
  std::string current;
  for (const auto& r : rows) {
    if (r.test != current) {
      current = r.test;
      fmt::print("\n[{}]\n{:<18} {:<44} {:>16} {:>16} {:>7}  {}\n", current, "integrator",
                 "quantity", "measured", "theory", "ratio", "note");
    }
    fmt::print("{:<18} {:<44} {:>16} {:>16} {:>7}  {}\n", r.integrator, r.quantity,
               value_text(r.measured, r.unconditional, r),
               value_text(r.theory, r.theory_unconditional, r),
               r.ratio ? fmt::format("{:.3f}", *r.ratio) : "", r.note);
  }
  if (!regions.empty())
    fmt::print("\nStability-region boundaries for {} methods: see --json (regions).\n",
               regions.size());
  return 0;
}

// One job per (test, integrator) pair, then one per integrator for its region boundary (with
// the linear test).
Plan stability_plan(const StabilityFlags& f) {
  struct State {
    StabilityFlags flags;
    std::vector<StabilityTest> tests;
    std::vector<const IntegratorEntry*> methods;
    StabilityOptions options;
    Progress progress;
  };
  auto st = std::make_shared<State>();
  st->flags = f;
  st->tests = selected_tests(f.tests);
  st->methods = selected_integrators(f.integrators);
  st->options.quick = f.quick;
  st->options.progress = [p = st.get()](const std::string& what) { p->progress.detail(what); };
  const std::size_t pairs = st->tests.size() * st->methods.size();
  const bool regions =
      std::find(st->tests.begin(), st->tests.end(), StabilityTest::linear) != st->tests.end();
  Plan plan;
  plan.what = "stability";
  for (StabilityTest test : st->tests)
    for (const IntegratorEntry* m : st->methods)
      plan.jobs.push_back({fmt::format("stability {} {}", test_name(test), m->info.name),
                           stability_cost(test, *m, f.quick),
                           {}});
  if (regions)
    for (const IntegratorEntry* m : st->methods)
      plan.jobs.push_back({fmt::format("stability region {}", m->info.name),
                           stability_cost(StabilityTest::linear, *m, f.quick),
                           {}});
  plan.run = [st, pairs](std::size_t i, const std::vector<const Bytes*>&) {
    const std::size_t n = st->methods.size();
    if (i >= pairs) {
      if (i == pairs) st->progress.done();  // the count restarts for the regions
      const IntegratorEntry& m = *st->methods[i - pairs];
      st->progress.step(n, "stability region " + m.info.name);
      return wire::encode(stability_region(m, st->options));
    }
    const StabilityTest test = st->tests[i / n];
    const IntegratorEntry& m = *st->methods[i % n];
    st->progress.step(pairs, fmt::format("stability {} {}", test_name(test), m.info.name));
    return wire::encode(stability_rows(test, m, st->options));
  };
  plan.finish = [st, pairs](std::vector<JobResult>& results, const RunInfo&) {
    st->progress.done();
    throw_on_failure(results);
    std::vector<StabilityRow> rows;
    nlohmann::json regions = nlohmann::json::array();
    for (std::size_t i = 0; i < results.size(); ++i) {
      if (i < pairs) {
        for (StabilityRow& r : wire::decode<std::vector<StabilityRow>>(results[i].bytes))
          rows.push_back(std::move(r));
        continue;
      }
      const auto boundary = wire::decode<std::vector<Complex>>(results[i].bytes);
      if (boundary.empty()) continue;
      nlohmann::json points = nlohmann::json::array();
      for (const Complex& z : boundary) points.push_back({z.real(), z.imag()});
      regions.push_back({{"integrator", st->methods[i - pairs]->info.name}, {"boundary", points}});
    }
    return print_stability(st->flags, rows, regions);
  };
  return plan;
}

}  // namespace

Action add_stability(CLI::App& app) {
  auto* cmd = app.add_subcommand("stability", "Measure stability limits beside theory");
  auto f = std::make_shared<StabilityFlags>();
  cmd->add_option("--integrator", f->integrators, "Integrator (repeatable; default: all)");
  cmd->add_option(
      "--test", f->tests,
      "linear, oscillator, decay, rotating, spring, cloth or softbody (repeatable; default: "
      "all)");
  cmd->add_flag("--quick", f->quick, "Coarser grids and shorter sweeps");
  cmd->add_flag("--json", f->json, "Machine-readable output on stdout");
  return planned_action(cmd, [f] { return stability_plan(*f); });
}

}  // namespace odestudy::app
