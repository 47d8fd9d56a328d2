// odestudy stability: linear stability limits measured from every integrator's step(), beside
// theory, on the linear test field, the oscillator and the lecture's problems.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "app/sweep_support.hpp"
#include "odestudy/analysis/stability.hpp"

namespace odestudy::app {

namespace {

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

int stability(const StabilityFlags& f) {
  const std::vector<StabilityTest> tests = selected_tests(f.tests);
  const std::vector<const IntegratorEntry*> methods = selected_integrators(f.integrators);
  Progress progress;
  StabilityOptions options;
  options.quick = f.quick;
  options.progress = [&](const std::string& what) { progress.detail(what); };

  std::vector<StabilityRow> rows;
  const std::size_t total = tests.size() * methods.size();
  for (StabilityTest test : tests)
    for (const IntegratorEntry* m : methods) {
      progress.step(total, fmt::format("stability {} {}", test_name(test), m->info.name));
      for (StabilityRow& r : stability_rows(test, *m, options)) rows.push_back(std::move(r));
    }
  progress.done();
  nlohmann::json regions = nlohmann::json::array();
  if (std::find(tests.begin(), tests.end(), StabilityTest::linear) != tests.end()) {
    for (const IntegratorEntry* m : methods) {
      progress.step(methods.size(), "stability region " + m->info.name);
      const std::vector<Complex> boundary = stability_region(*m, options);
      if (boundary.empty()) continue;
      nlohmann::json points = nlohmann::json::array();
      for (const Complex& z : boundary) points.push_back({z.real(), z.imag()});
      regions.push_back({{"integrator", m->info.name}, {"boundary", points}});
    }
  }
  progress.done();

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
  return [f]() { return stability(*f); };
}

}  // namespace odestudy::app
