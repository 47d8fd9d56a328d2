// The teaching pages against their data (tests/report_check.py): every number a page quotes
// beside theory is re-read from the data files it names and must give the same text, no
// decimal number in the prose comes from nowhere, and the command printed under every figure
// runs. Checked on the committed reports/ (the quick report's pages are checked by
// tests/test_report.cpp), and the checker itself on a small report made here, so that each of
// its failures is seen to fail.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "cli_run.hpp"

namespace {

namespace fs = std::filesystem;

struct Checked {
  int code = -1;
  std::string out;
};

Checked check(const std::string& args) {
  const auto o = odestudy::testing::run_shell(
      std::string("/usr/bin/python3 ") + ODESTUDY_SOURCE_DIR + "/tests/report_check.py " + args);
  return {o.code, o.out + o.err};
}

const std::string kReports = std::string(ODESTUDY_SOURCE_DIR) + "/reports";

TEST(ReportPages, CommittedNumbersComeFromTheData) {
  const Checked c = check("numbers " + kReports);
  EXPECT_EQ(c.code, 0) << c.out;
}

// Every `odestudy run` command printed under a figure of the committed pages, run as printed
// (the sweeps' commands run in ReportPagesSlow below).
TEST(ReportPages, FigureRunCommandsRun) {
  const Checked c = check("commands " + kReports + " " + ODESTUDY_CLI + " --sweeps skip");
  EXPECT_EQ(c.code, 0) << c.out;
  EXPECT_NE(c.out.find(" commands run, 0 failed"), std::string::npos) << c.out;
}

// All figure commands, the sweeps (convergence, stability, energy) as their quick variant: the
// same flags and --quick (the full sweeps take minutes).
TEST(ReportPagesSlow, EveryFigureCommandRuns) {
  const Checked c = check("commands " + kReports + " " + ODESTUDY_CLI + " --sweeps quick");
  EXPECT_EQ(c.code, 0) << c.out;
}

// A report of one page and one data file, then each way a page can disagree with its data.
class CheckerOnASmallReport : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("odestudy_pages_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "data");
    write("data/limits.json", R"({"rows": [{"method": "euler", "h": 0.25, "k": 4}]})");
    write("data/jobs.json", R"([{"part": "p", "output": "limits.json", "args": ["stability"],
                                 "command": "odestudy stability --json > limits.json"}])");
    write("page.md", page("0.25", "0.5"));
    write("page.numbers.json", R"({"page": "page.md",
      "numbers": [
        {"text": "0.25", "format": ".3g", "value": 0.25,
         "source": {"file": "limits.json", "path": ["rows", {"where": {"method": "euler"}}, "h"]}},
        {"text": "0.5", "format": ".3g", "value": 0.5,
         "source": {"expr": "2 / k", "args": {"k": {"file": "limits.json",
                                                   "path": ["rows", 0, "k"]}}}}],
      "strings": [], "notes_constants": [],
      "figures": [{"figure": "figures/f.png", "files": ["limits.json"],
                   "commands": ["odestudy stability --json > limits.json"]}]})");
  }
  void TearDown() override { fs::remove_all(dir_); }

  static std::string page(const std::string& measured, const std::string& theory) {
    return "# A page\n\nMeasured h = " + measured + " s, theory 2/k = " + theory +
           " s.\n\n![f](figures/f.png)\n\n`odestudy stability --json > limits.json`\n";
  }
  void write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  Checked numbers() { return check("numbers " + dir_.string()); }

  fs::path dir_;
};

TEST_F(CheckerOnASmallReport, AgreeingPagePasses) {
  const Checked c = numbers();
  EXPECT_EQ(c.code, 0) << c.out;
}

TEST_F(CheckerOnASmallReport, NumberThatDisagreesWithTheDataFails) {
  write("data/limits.json", R"({"rows": [{"method": "euler", "h": 0.3, "k": 4}]})");
  const Checked c = numbers();
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.out.find("quotes 0.25, the data give 0.3"), std::string::npos) << c.out;
}

TEST_F(CheckerOnASmallReport, FormulaIsRecomputedFromItsSources) {
  write("data/limits.json", R"({"rows": [{"method": "euler", "h": 0.25, "k": 1}]})");
  const Checked c = numbers();
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.out.find("quotes 0.5, the data give 2"), std::string::npos) << c.out;
}

TEST_F(CheckerOnASmallReport, HandTypedNumberFails) {
  write("page.md", page("0.25", "0.5") + "\nAbout 3.14 more, or 1e-3.\n");
  const Checked c = numbers();
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.out.find("the number 3.14"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("the number 1e-3"), std::string::npos) << c.out;
}

TEST_F(CheckerOnASmallReport, RecordedNumberMissingFromThePageFails) {
  write("page.md", page("0.26", "0.5"));
  const Checked c = numbers();
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.out.find("0.25 is recorded but not on the page"), std::string::npos) << c.out;
}

TEST_F(CheckerOnASmallReport, FigureWithoutItsCommandFails) {
  write("page.md", "# A page\n\nMeasured h = 0.25 s, theory 2/k = 0.5 s.\n\n![f](figures/f.png)\n");
  Checked c = numbers();
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.out.find("the lines under figures/f.png are not its commands"), std::string::npos)
      << c.out;
  write("page.md", page("0.25", "0.5"));
  write("data/jobs.json", "[]");
  c = numbers();
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.out.find("is not a job of the report"), std::string::npos) << c.out;
}

TEST_F(CheckerOnASmallReport, FailingCommandFails) {
  write("page.numbers.json", R"({"page": "page.md", "numbers": [], "strings": [],
      "notes_constants": [], "figures": [{"figure": "figures/f.png", "files": [],
      "commands": ["odestudy run --problem nope --integrator rk4 --dt 0.1 --json > x.json"]}]})");
  const Checked c = check("commands " + dir_.string() + " " + ODESTUDY_CLI);
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.out.find("exited with 2"), std::string::npos) << c.out;
}

}  // namespace
