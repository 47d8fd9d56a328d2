// odestudy list [--json]: the problems with their parameters, the integrators, and the
// mesher's parameters.
#include <fmt/format.h>

#include <iostream>

#include "app/common.hpp"
#include "odestudy/mesh/tet_mesh.hpp"

namespace odestudy::app {

namespace {

nlohmann::json accepted_json(const std::vector<ParameterSpec>& specs) {
  nlohmann::json accepted = nlohmann::json::object();
  for (const auto& s : specs) accepted[s.name] = s.accepted();
  return accepted;
}

void print_specs(const std::vector<ParameterSpec>& specs) {
  for (const auto& s : specs)
    fmt::print("      {:<14} = {:<10} {} ({})\n", s.name, s.default_text(), s.help, s.accepted());
}

}  // namespace

nlohmann::json list_json() {
  nlohmann::json problems = nlohmann::json::array();
  for (const auto& e : problem_registry()) {
    problems.push_back({{"name", e.name},
                        {"summary", e.summary},
                        {"kind", e.mechanical ? "mechanical" : "first-order"},
                        {"parameters", parameters_json(Parameters(e.parameters))},
                        {"accepted", accepted_json(e.parameters)},
                        {"has_exact", e.has_exact},
                        {"has_energy", e.has_energy}});
  }
  nlohmann::json integrators = nlohmann::json::array();
  for (const auto& e : integrator_registry()) {
    integrators.push_back({{"name", e.info.name},
                           {"order", e.info.order},
                           {"family", family_name(e.info.family)},
                           {"adaptive", e.info.adaptive},
                           {"summary", e.info.summary},
                           {"options", parameters_json(Parameters(e.options))}});
  }
  const auto mesher = mesh::mesh_parameter_specs();
  return {
      {"problems", problems},
      {"integrators", integrators},
      {"mesh",
       {{"parameters", parameters_json(Parameters(mesher))}, {"accepted", accepted_json(mesher)}}}};
}

namespace {

void print_table() {
  fmt::print("Problems (set parameters with --set name=value):\n");
  for (const auto& e : problem_registry()) {
    fmt::print("  {:<18} {:<12} {}\n", e.name, e.mechanical ? "mechanical" : "first-order",
               e.summary);
    print_specs(e.parameters);
  }
  fmt::print("\nIntegrators (options with --opt name=value):\n");
  for (const auto& e : integrator_registry()) {
    fmt::print("  {:<18} order {:<3} {:<10} {}\n", e.info.name, e.info.order,
               family_name(e.info.family), e.info.summary);
    print_specs(e.options);
  }
  fmt::print("\nMesher (odestudy mesh --set name=value):\n");
  print_specs(mesh::mesh_parameter_specs());
}

}  // namespace

Action add_list(CLI::App& app) {
  auto* cmd = app.add_subcommand("list", "List the problems and integrators");
  auto json = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json, "Machine-readable output on stdout");
  return [json]() {
    if (*json) {
      std::cout << list_json().dump(2) << "\n";
    } else {
      print_table();
    }
    return 0;
  };
}

}  // namespace odestudy::app
