// odestudy list [--json]: the problems with their parameters, and the integrators.
#include <fmt/format.h>

#include <iostream>

#include "app/common.hpp"

namespace odestudy::app {

nlohmann::json list_json() {
  nlohmann::json problems = nlohmann::json::array();
  for (const auto& e : problem_registry()) {
    nlohmann::json params = nlohmann::json::object();
    nlohmann::json accepted = nlohmann::json::object();
    params = parameters_json(Parameters(e.parameters));
    for (const auto& s : e.parameters) accepted[s.name] = s.accepted();
    problems.push_back({{"name", e.name},
                        {"summary", e.summary},
                        {"kind", e.mechanical ? "mechanical" : "first-order"},
                        {"parameters", params},
                        {"accepted", accepted},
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
  return {{"problems", problems}, {"integrators", integrators}};
}

namespace {

void print_table() {
  fmt::print("Problems (set parameters with --set name=value):\n");
  for (const auto& e : problem_registry()) {
    fmt::print("  {:<18} {:<12} {}\n", e.name, e.mechanical ? "mechanical" : "first-order",
               e.summary);
    for (const auto& s : e.parameters)
      fmt::print("      {:<14} = {:<10} {} ({})\n", s.name, s.default_text(), s.help, s.accepted());
  }
  fmt::print("\nIntegrators (options with --opt name=value):\n");
  for (const auto& e : integrator_registry()) {
    fmt::print("  {:<18} order {:<3} {:<10} {}\n", e.info.name, e.info.order,
               family_name(e.info.family), e.info.summary);
    for (const auto& s : e.options)
      fmt::print("      {:<14} = {:<10} {} ({})\n", s.name, s.default_text(), s.help, s.accepted());
  }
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
