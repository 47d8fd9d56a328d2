// The table of stability studies: each test's name and the function that makes its rows (one
// file per study in this folder). Adding a study: its StabilityTest value, its file, its line
// here.
#include "odestudy/analysis/stability/support.hpp"

namespace odestudy {

namespace {

struct Study {
  StabilityTest test;
  std::string_view name;
  std::vector<StabilityRow> (*rows)(const IntegratorEntry&, const StabilityOptions&);
};

const std::vector<Study>& studies() {
  static const std::vector<Study> table = {
      {StabilityTest::linear, "linear", stability::linear_rows},
      {StabilityTest::oscillator, "oscillator", stability::oscillator_rows},
      {StabilityTest::decay, "decay", stability::decay_rows},
      {StabilityTest::rotating, "rotating", stability::rotating_rows},
      {StabilityTest::spring, "spring", stability::spring_rows},
      {StabilityTest::cloth, "cloth", stability::cloth_rows},
  };
  return table;
}

const Study* find_study(StabilityTest t) {
  for (const Study& s : studies())
    if (s.test == t) return &s;
  return nullptr;
}

}  // namespace

std::string_view test_name(StabilityTest t) {
  const Study* s = find_study(t);
  return s != nullptr ? s->name : "?";
}

const std::vector<StabilityTest>& all_tests() {
  static const std::vector<StabilityTest> tests = [] {
    std::vector<StabilityTest> all;
    for (const Study& s : studies()) all.push_back(s.test);
    return all;
  }();
  return tests;
}

std::optional<StabilityTest> parse_test(std::string_view name) {
  for (const Study& s : studies())
    if (s.name == name) return s.test;
  return std::nullopt;
}

std::vector<StabilityRow> stability_rows(StabilityTest test, const IntegratorEntry& method,
                                         const StabilityOptions& options) {
  const Study* s = find_study(test);
  return s != nullptr ? s->rows(method, options) : std::vector<StabilityRow>{};
}

}  // namespace odestudy
