// The list of integrators. Adding one: write its file with an entry function, and add one
// line to the table in registry.cpp.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "odestudy/integrators/integrator.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {

struct IntegratorEntry {
  MethodInfo info;
  std::vector<ParameterSpec> options;  // integrator options (tolerances, caps, solvers)
  std::function<std::unique_ptr<Integrator>(const Parameters&)> make;
  // Estimated bytes of the method's own storage on a spring network of the given size with
  // the given options (its matrices, factors and vectors); empty when negligible beside the
  // problem's.
  std::function<double(const NetworkSize&, const Parameters&)> memory = {};
};

// The entry of a method class that has a static method() and is constructible from its
// options (or default-constructible when it has none).
template <class Method>
const IntegratorEntry& entry_for(std::vector<ParameterSpec> options = {}) {
  static const IntegratorEntry entry{
      Method::method(), std::move(options), [](const Parameters& o) -> std::unique_ptr<Integrator> {
        if constexpr (std::is_constructible_v<Method, const Parameters&>) {
          return std::make_unique<Method>(o);
        } else {
          return std::make_unique<Method>();
        }
      }};
  return entry;
}

const std::vector<IntegratorEntry>& integrator_registry();
const IntegratorEntry* find_integrator(std::string_view name);
std::vector<std::string> integrator_names();

// Builds the named integrator with default options, or with the given ones.
std::unique_ptr<Integrator> make_integrator(std::string_view name);
std::unique_ptr<Integrator> make_integrator(std::string_view name, const Parameters& options);

}  // namespace odestudy
