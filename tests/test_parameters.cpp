#include <gtest/gtest.h>

#include "odestudy/problems/parameters.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy {
namespace {

Parameters sample() {
  return Parameters({ParameterSpec::positive("ks", 10.0, "stiffness"),
                     ParameterSpec::integer("n", 8, 2, 512, "grid size"),
                     ParameterSpec::flag("anchored", false, "fixed"),
                     ParameterSpec::choice("law", {"absolute", "strain"}, 0, "law")});
}

TEST(Parameters, DefaultsAndValidValues) {
  Parameters p = sample();
  EXPECT_DOUBLE_EQ(p.real("ks"), 10.0);
  p.set("ks", "2.5e3");
  EXPECT_DOUBLE_EQ(p.real("ks"), 2500.0);
  p.set("n", "32");
  EXPECT_EQ(p.integer("n"), 32);
  p.set("anchored", "true");
  EXPECT_TRUE(p.flag("anchored"));
  p.set("law", "strain");
  EXPECT_EQ(p.choice("law"), "strain");
  EXPECT_EQ(p.text("law"), "strain");
}

TEST(Parameters, RejectsWithAClearMessage) {
  Parameters p = sample();
  for (const char* bad : {"0", "-1", "nan", "inf", "abc", "1e400", "", "3x"}) {
    try {
      p.set("ks", bad);
      ADD_FAILURE() << "accepted ks=" << bad;
    } catch (const InvalidParameter& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("ks"), std::string::npos) << msg;
      EXPECT_NE(msg.find("> 0"), std::string::npos) << msg;
    }
  }
  EXPECT_THROW(p.set("n", "1"), InvalidParameter);
  EXPECT_THROW(p.set("n", "2.5"), InvalidParameter);
  EXPECT_THROW(p.set("n", "99999999999999999999999"), InvalidParameter);
  EXPECT_THROW(p.set("law", "linear"), InvalidParameter);
  EXPECT_THROW(p.set("anchored", "maybe"), InvalidParameter);
  EXPECT_THROW(p.set("unknown", "1"), InvalidParameter);
  EXPECT_DOUBLE_EQ(p.real("ks"), 10.0);  // a rejected value leaves the old one
}

TEST(Parameters, SplitAssignment) {
  EXPECT_EQ(split_assignment("ks=3").first, "ks");
  EXPECT_EQ(split_assignment("ks=3").second, "3");
  EXPECT_THROW(split_assignment("ks"), InvalidParameter);
  EXPECT_THROW(split_assignment("=3"), InvalidParameter);
  EXPECT_THROW(split_assignment("ks="), InvalidParameter);
}

TEST(ProblemRegistry, BuildsEveryProblemWithDefaults) {
  for (const auto& entry : problem_registry()) {
    auto p = make_problem(entry.name);
    ASSERT_TRUE(p);
    EXPECT_EQ(p->name(), entry.name);
    EXPECT_EQ(p->mechanical() != nullptr, entry.mechanical) << entry.name;
    EXPECT_EQ(p->exact(0.0).has_value(), entry.has_exact) << entry.name;
    EXPECT_EQ(p->energy(p->initial_state()).has_value(), entry.has_energy) << entry.name;
  }
  EXPECT_THROW(make_problem("pendulum"), InvalidParameter);
  EXPECT_THROW(make_problem("damped-spring", {"stretch=-2"}), InvalidParameter);
}

}  // namespace
}  // namespace odestudy
