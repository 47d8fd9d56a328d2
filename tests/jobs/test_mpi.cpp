// The job layer under mpirun (ctest label mpi): on 2 ranks and on 3 (oversubscribed on this
// 2-core machine) convergence, stability, energy and a part of the quick report give the
// serial run's bytes; a rank killed while it runs a job ends the run with a line naming it and
// the job, and leaves the previous report as it was (also when it dies with its result on the
// way to rank 0); a job past --job-timeout ends the run; a bad command line is reported once,
// by rank 0. mpirun runs as root here (CI) and as a user elsewhere: mpirun_environment()
// allows both. No process outlives a test (processes.hpp).
#include <gtest/gtest.h>

#include "selections.hpp"

namespace {

namespace fs = std::filesystem;
using namespace odestudy::testing;

struct Ranks {
  int n;
  bool oversubscribe;
};
const Ranks kRankCounts[] = {{2, false}, {3, true}};

TEST(Mpi, ConvergenceGivesTheSerialBytes) {
  const fs::path dir = scratch("mpi_convergence");
  const Outcome serial = run_odestudy(kConvergence + " --csv " + (dir / "serial.csv").string());
  ASSERT_EQ(serial.code, 0) << serial.err;
  for (const Ranks& r : kRankCounts) {
    const fs::path csv = dir / ("mpi" + std::to_string(r.n) + ".csv");
    const Outcome o = mpirun(r.n, kConvergence + " --csv " + csv.string(), r.oversubscribe);
    ASSERT_EQ(o.code, 0) << o.err;
    EXPECT_TRUE(o.out == serial.out) << "-n " << r.n;
    EXPECT_TRUE(slurp(csv) == slurp(dir / "serial.csv")) << "-n " << r.n;
    EXPECT_EQ(o.leftovers, 0u);
  }
  fs::remove_all(dir);
}

TEST(Mpi, StabilityAndEnergyGiveTheSerialBytes) {
  for (const std::string& command : {kStability, kEnergy}) {
    const Outcome serial = run_odestudy(command);
    ASSERT_EQ(serial.code, 0) << serial.err;
    for (const Ranks& r : kRankCounts) {
      const Outcome o = mpirun(r.n, command, r.oversubscribe);
      ASSERT_EQ(o.code, 0) << o.err;
      EXPECT_TRUE(o.out == serial.out) << command << " -n " << r.n;
      EXPECT_EQ(o.leftovers, 0u);
    }
  }
}

TEST(Mpi, CollideGivesTheSerialBytes) {
  const Outcome serial = run_odestudy(kCollide);
  ASSERT_EQ(serial.code, 0) << serial.err;
  const Outcome o = mpirun(2, kCollide);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_TRUE(o.out == serial.out);
  EXPECT_EQ(o.leftovers, 0u);
}

// The report's data files of `args` serially and under mpirun -n 2 and -n 3: the same bytes.
void expect_report_data_as_serial(const std::string& args, const std::string& tag) {
  const fs::path serial_dir = scratch(tag + "_serial");
  const Outcome serial = run_odestudy(args + " --out " + serial_dir.string());
  ASSERT_EQ(serial.code, 0) << serial.out << serial.err;
  const auto expected = data_files(serial_dir);
  EXPECT_GE(expected.size(), 10u);
  for (const Ranks& r : kRankCounts) {
    const fs::path dir = scratch(tag + "_" + std::to_string(r.n));
    const Outcome o = mpirun(r.n, args + " --out " + dir.string(), r.oversubscribe);
    ASSERT_EQ(o.code, 0) << o.out << o.err;
    EXPECT_NE(o.out.find(std::to_string(r.n) + " MPI ranks"), std::string::npos) << o.out;
    const auto files = data_files(dir);
    EXPECT_EQ(files.size(), expected.size());
    for (const auto& [name, bytes] : expected) {
      const auto it = files.find(name);
      EXPECT_TRUE(it != files.end() && it->second == bytes) << name << " differs, -n " << r.n;
    }
    EXPECT_EQ(o.leftovers, 0u);
    fs::remove_all(dir);
  }
  fs::remove_all(serial_dir);
}

TEST(Mpi, QuickReportGivesTheSerialData) {
  expect_report_data_as_serial(kReport, "mpi_report");
}

// Every part of the quick report (its data; the pages are rendered from them by one program
// on rank 0 alone), three times over: minutes.
TEST(Mpi, SlowWholeQuickReportGivesTheSerialData) {
  expect_report_data_as_serial("report --quick --no-render", "mpi_whole_report");
}

// A run of the report's cloth part that a dead rank stopped: it failed, said that the previous
// report in `dir` (whose files were `before`) is unchanged, and it is; then `dir` is removed.
void expect_stopped_with_the_report_kept(const Outcome& o, const fs::path& dir,
                                         const std::map<std::string, std::string>& before) {
  EXPECT_NE(o.code, 0);
  EXPECT_NE(o.err.find("is unchanged"), std::string::npos) << o.err;
  EXPECT_TRUE(snapshot(dir) == before) << "the previous report was changed";
  EXPECT_LT(o.seconds, 60.0);
  EXPECT_EQ(o.leftovers, 0u);
  fs::remove_all(dir);
}

// Rank 1 is killed once it is computing: its job thread (app/mpi_ranks.cpp) has run for 0.5 s
// of processor time. The process's own time is no sign of it: under the sanitizers start-up
// alone takes seconds, and a rank killed before rank 0 schedules is not this test's case.
// mpirun stops the others, rank 0 names the rank and its job, and the previous report is left
// byte for byte. The thread's time is summed over its jobs, so the kill can land between two
// of them (the cloth part's jobs take 0.15 to 0.2 s); that ending is reported too ("ended
// between jobs") and checked the same way, and the run is repeated, up to 4 times, until one
// kill lands inside a job, the case whose message names the rank's pid and its job.
TEST(Mpi, AKilledRankIsReportedAndThePreviousReportKept) {
  bool inside_a_job = false;
  for (int attempt = 0; attempt < 4 && !inside_a_job; ++attempt) {
    const fs::path dir = previous_report("odestudy_jobs_mpi_killed");
    const auto before = snapshot(dir);
    pid_t victim = 0;
    const Outcome o = mpirun(2, "report --quick --part cloth --no-render --out " + dir.string(),
                             false, [&](pid_t run) {
                               if (victim == 0)
                                 for (pid_t p : descendants(run))
                                   if (environment_of(p, "OMPI_COMM_WORLD_RANK") == "1") victim = p;
                               if (victim == 0) return true;
                               if (thread_cpu_seconds(victim, "odestudy-jobs") < 0.5) return true;
                               ::kill(victim, SIGKILL);
                               return false;
                             });
    ASSERT_NE(victim, 0) << o.err;
    inside_a_job = o.err.find("ended while running job ") != std::string::npos;
    if (inside_a_job) {
      EXPECT_NE(o.err.find("rank 1 (pid " + std::to_string(victim)), std::string::npos) << o.err;
    } else {
      EXPECT_NE(o.err.find("rank 1 ended between jobs"), std::string::npos) << o.err;
    }
    expect_stopped_with_the_report_kept(o, dir, before);
  }
  EXPECT_TRUE(inside_a_job) << "no kill of 4 landed inside a job";
}

// Rank 1 dies right after it posted its first result (ODESTUDY_FAULT, app/mpi_ranks.cpp),
// before rank 0 has received it. A cloth job's result is 0.1 to 1 MB: Open MPI sends it by
// rendezvous and rank 0 reads it out of rank 1's memory, which is gone, so that receive never
// completes. Rank 0 must still take mpirun's SIGTERM, name rank 1 with the job whose result
// did not arrive, and leave the previous report as it was (a blocking receive hung there and
// mpirun's SIGKILL ended rank 0 without a word).
TEST(Mpi, ARankDeadWithItsResultOnTheWayIsReported) {
  const fs::path dir = previous_report("odestudy_jobs_mpi_in_transit");
  const auto before = snapshot(dir);
  const Outcome o = mpirun(2, "report --quick --part cloth --no-render --out " + dir.string(),
                           false, {}, {"ODESTUDY_FAULT=die-after-result"});
  EXPECT_NE(o.err.find("rank 1 (pid "), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("ended while running job "), std::string::npos) << o.err;
  expect_stopped_with_the_report_kept(o, dir, before);
}

TEST(Mpi, AJobPastTheTimeoutEndsTheRun) {
  // The pair takes about 10 s of processor time, its reference 0.05 s.
  const Outcome o =
      mpirun(2, "convergence --problem cloth --integrator implicit-euler --json --job-timeout 1");
  EXPECT_NE(o.code, 0);
  EXPECT_NE(o.err.find("has run job 2/2 (convergence cloth implicit-euler) for longer than "
                       "--job-timeout 1 s"),
            std::string::npos)
      << o.err;
  EXPECT_LT(o.seconds, 15.0);
  EXPECT_TRUE(o.out.empty());
  EXPECT_EQ(o.leftovers, 0u);
}

// A rank stopped (SIGSTOP) while it runs a job sends no heartbeat: after 60 s rank 0 ends the
// run, naming it.
TEST(Mpi, SlowAStoppedRankIsTakenAsHung) {
  pid_t victim = 0;
  const Outcome o = mpirun(2,
                           "convergence --problem cloth --integrator implicit-euler --integrator "
                           "implicit-midpoint --json",
                           false, [&](pid_t run) {
                             for (pid_t p : descendants(run))
                               if (environment_of(p, "OMPI_COMM_WORLD_RANK") == "1" &&
                                   thread_cpu_seconds(p, "odestudy-jobs") > 1.0) {
                                 victim = p;
                                 ::kill(p, SIGSTOP);
                                 return false;
                               }
                             return true;
                           });
  ASSERT_NE(victim, 0);
  EXPECT_NE(o.code, 0);
  EXPECT_NE(o.err.find("rank 1 (pid " + std::to_string(victim) + " on "), std::string::npos)
      << o.err;
  EXPECT_NE(o.err.find("has not answered for 60 s while running job "), std::string::npos) << o.err;
  EXPECT_TRUE(o.out.empty());
  EXPECT_EQ(o.leftovers, 0u);
}

TEST(Mpi, ABadCommandLineIsReportedOnceByRankZero) {
  for (const char* flag : {"--jobs 0", "--jobs 2"}) {
    const Outcome o = mpirun(2, kStability + " " + std::string(flag));
    EXPECT_NE(o.code, 0);
    const auto first = o.err.find("odestudy: error: --jobs: invalid value");
    EXPECT_NE(first, std::string::npos) << o.err;
    EXPECT_EQ(o.err.find("odestudy: error:", first + 1), std::string::npos) << o.err;
    EXPECT_EQ(o.leftovers, 0u);
  }
}

}  // namespace
