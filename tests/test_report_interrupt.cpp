// Interrupting `odestudy report` while its jobs run: the running job is stopped, the staged
// files are removed, the previous report stays byte for byte as it was, one line says so and
// the exit code is 128 + the signal (130 for SIGINT). The previous report is a copy of the
// committed reports/ (pages, data and figures); the slow test interrupts a report over a
// fresh quick report and then reruns it to the end.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <string>
#include <thread>

#include "cli_run.hpp"
#include "report_dirs.hpp"

namespace {

namespace fs = std::filesystem;
using odestudy::testing::slurp;
using odestudy::testing::snapshot;
using clock_type = std::chrono::steady_clock;

// The processes whose parent is pid.
std::set<pid_t> children_of(pid_t pid) {
  std::set<pid_t> out;
  for (const auto& [p, parent] : odestudy::testing::parents())
    if (parent == pid) out.insert(p);
  return out;
}

struct Interrupted {
  int code = -1;  // exit code, -1 if killed by a signal or not finished
  std::string out, err;
  double seconds_to_exit = 0.0;  // from the signal
  std::set<pid_t> jobs;          // the report's children when the signal was sent
};

// Starts `odestudy report --quick --out dir`, waits until a job has been running for a
// second, sends signo and waits (at most 30 s) for the report to exit.
Interrupted interrupt_report(const fs::path& dir, int signo) {
  const fs::path out_file = dir.string() + ".out", err_file = dir.string() + ".err";
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::freopen(out_file.c_str(), "w", stdout);
    std::freopen(err_file.c_str(), "w", stderr);
    ::execl(ODESTUDY_CLI, ODESTUDY_CLI, "report", "--quick", "--out", dir.c_str(),
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  Interrupted r;
  const auto give_up = clock_type::now() + std::chrono::seconds(30);
  while (r.jobs.empty() && clock_type::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    r.jobs = children_of(pid);
  }
  std::this_thread::sleep_for(std::chrono::seconds(1));
  r.jobs.merge(children_of(pid));
  const auto sent = clock_type::now();
  ::kill(pid, signo);
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (clock_type::now() - sent > std::chrono::seconds(30)) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      ADD_FAILURE() << "the report did not exit within 30 s of the signal";
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  r.seconds_to_exit = std::chrono::duration<double>(clock_type::now() - sent).count();
  if (WIFEXITED(status)) r.code = WEXITSTATUS(status);
  r.out = slurp(out_file);
  r.err = slurp(err_file);
  fs::remove(out_file);
  fs::remove(err_file);
  return r;
}

// The checks after an interrupted report over `before`.
void expect_interrupted_cleanly(const fs::path& dir,
                                const std::map<std::string, std::string>& before,
                                const Interrupted& r, int signo) {
  EXPECT_EQ(r.code, 128 + signo) << r.out << r.err;
  EXPECT_LT(r.seconds_to_exit, 5.0) << "the running job was not stopped promptly";
  EXPECT_FALSE(r.jobs.empty()) << "no job was running when the signal was sent";
  for (pid_t job : r.jobs) EXPECT_NE(::kill(job, 0), 0) << "job " << job << " outlived the report";
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("interrupted"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("unchanged"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("run the same command again"), std::string::npos) << r.err;
  const auto after = snapshot(dir);
  for (const auto& [path, bytes] : before) {
    const auto it = after.find(path);
    if (it == after.end()) {
      ADD_FAILURE() << path << " was removed";
    } else {
      EXPECT_TRUE(it->second == bytes) << path << " was changed";
    }
  }
  for (const auto& [path, bytes] : after)
    EXPECT_TRUE(before.count(path)) << path << " was left behind";
}

fs::path previous_report(const std::string& tag) {
  return odestudy::testing::previous_report("odestudy_interrupt_" + tag);
}

TEST(ReportInterrupt, SigintStopsTheJobsAndKeepsThePreviousReport) {
  const fs::path dir = previous_report("int");
  const auto before = snapshot(dir);
  ASSERT_GT(before.size(), 40u);
  const Interrupted r = interrupt_report(dir, SIGINT);
  expect_interrupted_cleanly(dir, before, r, SIGINT);
  fs::remove_all(dir);
}

TEST(ReportInterrupt, SigtermStopsTheJobsAndKeepsThePreviousReport) {
  const fs::path dir = previous_report("term");
  const auto before = snapshot(dir);
  const Interrupted r = interrupt_report(dir, SIGTERM);
  expect_interrupted_cleanly(dir, before, r, SIGTERM);
  fs::remove_all(dir);
}

// Over a fresh quick report: interrupted, it stays as it was; rerun, the report completes.
TEST(ReportInterrupt, SlowRerunAfterAnInterruptFinishesTheReport) {
  const fs::path dir =
      fs::temp_directory_path() / ("odestudy_interrupt_rerun_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string command = "report --quick --out " + dir.string();
  const auto first = odestudy::testing::run_cli(command);
  ASSERT_EQ(first.code, 0) << first.out << first.err;
  const auto before = snapshot(dir);
  const Interrupted r = interrupt_report(dir, SIGINT);
  expect_interrupted_cleanly(dir, before, r, SIGINT);

  const auto rerun = odestudy::testing::run_cli(command);
  ASSERT_EQ(rerun.code, 0) << rerun.out << rerun.err;
  EXPECT_NE(rerun.out.find("report: pages in"), std::string::npos) << rerun.out;
  const auto after = snapshot(dir);
  for (const auto& [path, bytes] : after) {
    EXPECT_EQ(path.find(".staging"), std::string::npos) << path;
    EXPECT_EQ(path.find(".tmp"), std::string::npos) << path;
  }
  // The same files as the first report (contents differ by the date and the timings).
  std::set<std::string> names_before, names_after;
  for (const auto& [path, bytes] : before) names_before.insert(path);
  for (const auto& [path, bytes] : after) names_after.insert(path);
  EXPECT_EQ(names_before, names_after);
  EXPECT_NE(slurp(dir / "README.md").find("Generated by"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
