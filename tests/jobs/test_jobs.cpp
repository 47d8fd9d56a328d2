// The job layer on one machine (--jobs N): the same bytes as the serial run, the most costly
// job first by a previous run's timings, a job past --job-timeout ends the run naming it, a job
// whose process is killed is a failed job (the report keeps that part's previous data), bad
// values of the options are refused, and no process is left behind.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>

#include "selections.hpp"

namespace {

namespace fs = std::filesystem;
using namespace odestudy::testing;

void expect_same_output(const std::string& command, const std::string& extra) {
  const fs::path dir = scratch("same");
  const Outcome serial = run_odestudy(command + " --csv " + (dir / "serial.csv").string());
  ASSERT_EQ(serial.code, 0) << serial.err;
  const Outcome parallel =
      run_odestudy(command + " --csv " + (dir / "parallel.csv").string() + " " + extra);
  ASSERT_EQ(parallel.code, 0) << parallel.err;
  EXPECT_GT(serial.out.size(), 1000u);
  EXPECT_TRUE(serial.out == parallel.out) << command << " " << extra;
  EXPECT_TRUE(slurp(dir / "serial.csv") == slurp(dir / "parallel.csv"));
  EXPECT_EQ(parallel.leftovers, 0u);
  fs::remove_all(dir);
}

TEST(Jobs, LocalConvergenceGivesTheSerialBytes) {
  expect_same_output(kConvergence, "--jobs 3");
}

TEST(Jobs, LocalStabilityAndEnergyGiveTheSerialBytes) {
  for (const std::string& command : {kStability, kEnergy}) {
    const Outcome serial = run_odestudy(command);
    ASSERT_EQ(serial.code, 0) << serial.err;
    EXPECT_GT(serial.out.size(), 1000u);
    for (const char* jobs : {"--jobs 1", "--jobs 3"}) {
      const Outcome parallel = run_odestudy(command + " " + jobs);
      ASSERT_EQ(parallel.code, 0) << parallel.err;
      EXPECT_TRUE(serial.out == parallel.out) << command << " " << jobs;
    }
  }
}

TEST(Jobs, LocalCollideGivesTheSerialBytes) {
  const Outcome serial = run_odestudy(kCollide);
  ASSERT_EQ(serial.code, 0) << serial.err;
  EXPECT_GT(serial.out.size(), 1000u);
  const Outcome parallel = run_odestudy(kCollide + " --jobs 2");
  ASSERT_EQ(parallel.code, 0) << parallel.err;
  EXPECT_TRUE(serial.out == parallel.out);
  EXPECT_EQ(parallel.leftovers, 0u);
}

TEST(Jobs, LocalReportGivesTheSerialData) {
  const fs::path a = scratch("report_serial"), b = scratch("report_local");
  const Outcome serial = run_odestudy(kReport + " --out " + a.string());
  ASSERT_EQ(serial.code, 0) << serial.out << serial.err;
  const Outcome parallel = run_odestudy(kReport + " --jobs 2 --out " + b.string());
  ASSERT_EQ(parallel.code, 0) << parallel.out << parallel.err;
  EXPECT_NE(parallel.out.find("2 local processes"), std::string::npos) << parallel.out;
  const auto files = data_files(a);
  EXPECT_GE(files.size(), 10u);
  EXPECT_TRUE(files == data_files(b));
  for (const auto& [name, bytes] : data_files(b)) EXPECT_TRUE(files.count(name)) << name;
  fs::remove_all(a);
  fs::remove_all(b);
}

// The second run schedules by the first run's times: on one process, in decreasing order.
TEST(Jobs, TheMostCostlyJobRunsFirst) {
  const fs::path dir = scratch("order");
  const std::string timings = (dir / "timings.json").string();
  const Outcome first = run_odestudy(kStability + " --jobs 1 --timings " + timings);
  ASSERT_EQ(first.code, 0) << first.err;
  const auto measured = nlohmann::json::parse(slurp(timings));
  EXPECT_EQ(measured["costs"], "static estimates");
  std::map<std::string, double> cost;
  for (const auto& j : measured["jobs"]) cost[j["label"]] = j["cpu_seconds"];
  EXPECT_GT(cost.size(), 10u);
  const Outcome second = run_odestudy(kStability + " --jobs 1 --timings " + timings);
  ASSERT_EQ(second.code, 0) << second.err;
  EXPECT_TRUE(first.out == second.out);
  auto rerun = nlohmann::json::parse(slurp(timings));
  EXPECT_NE(rerun["costs"].get<std::string>().find("the timings of a previous run"),
            std::string::npos);
  std::vector<std::pair<double, std::string>> by_start;
  for (const auto& j : rerun["jobs"]) by_start.emplace_back(j["start"], j["label"]);
  std::sort(by_start.begin(), by_start.end());
  for (std::size_t k = 1; k < by_start.size(); ++k)
    EXPECT_GE(cost[by_start[k - 1].second], cost[by_start[k].second])
        << by_start[k - 1].second << " started before " << by_start[k].second;
  fs::remove_all(dir);
}

TEST(Jobs, AJobPastTheTimeoutEndsTheRunAndNamesIt) {
  const fs::path dir = scratch("timeout");
  const fs::path csv = dir / "out.csv";
  // The pair takes about 10 s of processor time, its reference 0.05 s.
  const Outcome o = run_odestudy(
      "convergence --problem cloth --integrator implicit-euler --json --jobs 2 --job-timeout 1 "
      "--csv " +
      csv.string());
  EXPECT_EQ(o.code, 1) << o.err;
  EXPECT_EQ(lines(o.err), 1) << o.err;
  EXPECT_NE(o.err.find("job 2/2 (convergence cloth implicit-euler) ran longer than "
                       "--job-timeout 1 s (local process "),
            std::string::npos)
      << o.err;
  EXPECT_TRUE(o.out.empty());
  EXPECT_TRUE(fs::is_empty(dir)) << "an output file was left";
  EXPECT_LT(o.seconds, 8.0);
  EXPECT_EQ(o.leftovers, 0u);
  fs::remove_all(dir);
}

// A job whose process dies is a failed job: the report keeps that part's previous data and
// updates the others.
TEST(Jobs, AKilledJobIsAFailedPartAndItsDataIsKept) {
  const fs::path dir = previous_report("odestudy_jobs_killed_job");
  const auto before = snapshot(dir / "data");
  bool killed = false;
  const Outcome o = run_process({ODESTUDY_CLI, "report", "--quick", "--part", "stability", "--part",
                                 "cloth", "--no-render", "--out", dir.string()},
                                {}, 240.0, [&](pid_t report) {
                                  // The first busy job process (the quick report's largest
                                  // jobs take 0.15 to 0.2 s of processor time; polled every
                                  // 20 ms).
                                  for (pid_t p : descendants(report))
                                    if (cpu_seconds(p) > 0.08 && !killed) {
                                      killed = ::kill(p, SIGKILL) == 0;
                                      return false;
                                    }
                                  return true;
                                });
  ASSERT_TRUE(killed);
  EXPECT_EQ(o.code, 1) << o.out << o.err;
  EXPECT_NE(o.out.find("report: FAILED part"), std::string::npos) << o.out;
  EXPECT_NE(o.err.find("was killed by signal 9"), std::string::npos) << o.err;
  const auto after = snapshot(dir / "data");
  // The failed part's files are those of the previous report; the other part's are new.
  std::string failed = o.out.substr(o.out.find("FAILED part ") + 12);
  failed = failed.substr(0, failed.find(' '));
  ASSERT_TRUE(failed == "stability" || failed == "cloth") << o.out;
  const std::string kept = failed == "stability" ? "stability_" : "cloth_";
  int compared = 0;
  for (const auto& [path, bytes] : before)
    if (path.rfind(kept, 0) == 0) {
      EXPECT_TRUE(after.at(path) == bytes) << path << " of the failed part was changed";
      ++compared;
    }
  EXPECT_GT(compared, 0);
  EXPECT_EQ(o.leftovers, 0u);
  fs::remove_all(dir);
}

TEST(Jobs, BadValuesOfTheJobOptionsAreRefused) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--jobs 0", "--jobs: invalid value '0'; accepted: an integer in [1, 1024]"},
      {"--jobs two", "--jobs: invalid value 'two'; accepted: an integer in [1, 1024]"},
      {"--job-timeout -1", "--job-timeout: invalid value '-1'; accepted: a finite real number > 0"},
      {"--timings /nonexistent/t.json", "--timings: cannot write '/nonexistent/t.json'"},
  };
  for (const auto& [flag, message] : cases) {
    const Outcome o = run_odestudy(kStability + " " + flag);
    EXPECT_EQ(o.code, 2) << flag;
    EXPECT_EQ(lines(o.err), 1) << o.err;
    EXPECT_NE(o.err.find(message), std::string::npos) << o.err;
  }
  const Outcome part = run_odestudy("report --part pages --out /tmp/never");
  EXPECT_EQ(part.code, 2);
  EXPECT_NE(part.err.find("--part: unknown part 'pages'; accepted: convergence, stability"),
            std::string::npos)
      << part.err;
  EXPECT_FALSE(fs::exists("/tmp/never"));
}

}  // namespace
