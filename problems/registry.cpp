#include "odestudy/problems/registry.hpp"

#include <fmt/format.h>

namespace odestudy {

// One line per problem: the entry function lives in the problem's own file.
const ProblemEntry& exponential_decay_entry();
const ProblemEntry& rotating_field_entry();
const ProblemEntry& damped_spring_entry();
const ProblemEntry& cloth_entry();
const ProblemEntry& softbody_entry();
const ProblemEntry& softbodies_entry();

const std::vector<ProblemEntry>& problem_registry() {
  static const std::vector<ProblemEntry> entries = {
      exponential_decay_entry(), rotating_field_entry(), damped_spring_entry(), cloth_entry(),
      softbody_entry(),          softbodies_entry(),
  };
  return entries;
}

const ProblemEntry* find_problem(std::string_view name) {
  for (const auto& e : problem_registry())
    if (e.name == name) return &e;
  return nullptr;
}

std::vector<std::string> problem_names() {
  std::vector<std::string> names;
  for (const auto& e : problem_registry()) names.push_back(e.name);
  return names;
}

std::unique_ptr<Problem> make_problem(std::string_view name,
                                      const std::vector<std::string>& assignments) {
  const ProblemEntry* entry = find_problem(name);
  if (entry == nullptr) {
    std::string names;
    for (const auto& n : problem_names()) names += (names.empty() ? "" : ", ") + n;
    throw InvalidParameter(fmt::format("unknown problem '{}'; accepted: {}", name, names));
  }
  Parameters params(entry->parameters);
  for (const auto& a : assignments) {
    auto [key, value] = split_assignment(a);
    params.set(key, value);
  }
  return entry->make(params);
}

}  // namespace odestudy
