// The job layer of the command line: a subcommand's work as a list of independent jobs, run in
// this process, on N local processes (--jobs N) or across the ranks of an MPI run
// (`mpirun -n K odestudy ...`), with the same output whichever way they ran.
//
// A plan is the list of jobs, a function that runs job i and returns its result as bytes
// (app/wire.hpp), and a function that prints the command's output from all results in job
// order. Job i is deterministic and self-contained: it may run in any process, and every
// process that builds the plan from the same command line builds the same list. So the output
// is byte for byte that of the serial run (wall times aside) for any number of processes.
//
// Scheduling: a job is handed to the first worker that becomes free, the most costly ready
// job first (cost: the job's processor time in the timing file of a previous run when there is
// one, else the plan's static estimate; a job that others need counts with the longest chain
// that waits on it). Processor time, not wall time: on a shared machine the wall time of a job
// says more about the load than about the job. Results are written by the root process only (rank
// 0, or the parent of the local workers), atomically as by the serial run.
//
// Modes (execute):
//   serial       no --jobs, no mpirun: the jobs run one after another in this process, as
//                before the layer existed;
//   local        --jobs N (or a plan that isolates its jobs, as the report does): every job
//                runs in a process of its own forked from this one, at most N at a time; the
//                parent only schedules, so a job that crashes is a failed job, and an
//                interrupt stops the running jobs;
//   mpi          launched by mpirun (Open MPI, or any launcher setting PMIX_RANK/PMI_RANK):
//                every rank builds the plan; rank 0 schedules on its main thread and computes
//                on a second one, the others compute and report back. Nothing forks inside a
//                rank: the jobs run in-process (see run_captured for whole commands).
// A rank that dies or stops answering, or a job that runs longer than --job-timeout, ends the
// run with one line naming the rank (or local process) and the job; the plan's `stopped`
// says what was kept (the report: the previous report, untouched).
//
// Adding a subcommand to the layer: build its work as a Plan (a job per independent piece,
// a wire::Fields specialization for the piece's result, a finish that prints what the serial
// loop printed) and return planned_action(cmd, make_plan) from its add_* function; see
// app/cmd_stability.cpp for the smallest example. The report then runs the command's jobs
// among its own, and --jobs, --job-timeout, --timings and mpirun work for it at once.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace odestudy::app {

using Bytes = std::string;

struct PlanJob {
  std::string label;               // names the job in messages and in the timing file
  double cost = 1.0;               // static estimate of its time [s on one core]
  std::vector<std::size_t> needs;  // earlier jobs whose results it reads
};

struct JobResult {
  bool ok = false;
  Bytes bytes;               // the result (ok)
  std::string error;         // why it failed (not ok): the exception's message, or the signal
  double seconds = 0.0;      // wall time
  double cpu_seconds = 0.0;  // processor time of the thread that ran it
  int worker = 0;            // the MPI rank or local worker slot that ran it
};

// How the jobs ran, for the command's summary.
struct RunInfo {
  std::string mode;      // "serial", "2 local processes", "3 MPI ranks"
  double seconds = 0.0;  // wall time of the jobs
  std::string costs;     // where the scheduling costs came from
};

// Why a run ended before its jobs did.
struct Stop {
  int signal = 0;     // SIGINT / SIGTERM received (0: none)
  std::string cause;  // a rank that died or hung, a job past its timeout ("" for an interrupt)
  bool all_ending = false;  // every other rank received the signal too (mpirun is ending them)
};

struct Plan {
  std::vector<PlanJob> jobs;
  // Job i from the results of its needs (in the order of PlanJob::needs). Throws on failure: the
  // job fails, the others go on.
  std::function<Bytes(std::size_t i, const std::vector<const Bytes*>& needs)> run;
  // On the root process, before the first job: checks that may refuse the command (an output
  // file that cannot be written). Optional.
  std::function<void()> prepare;
  // On the root process, once every job has ended: prints and writes the output from the
  // results (in job order; failed jobs included); returns the exit code.
  std::function<int(std::vector<JobResult>& results, const RunInfo& info)> finish;
  // On the root process when the run stopped early: one line on stderr, returns the exit code.
  // Optional; the default names the cause and exits with 128 + signal, or 1.
  std::function<int(const Stop&)> stopped;
  // Run every job in a process of its own even without --jobs (the report: a crashing job is
  // a failed part, an interrupt stops it).
  bool isolate = false;
  // Where the timings of the jobs are read and written when --timings is not given ("": none).
  std::string timings_file;
  // "report", "convergence", ...: the progress line and the messages.
  std::string what;
};

struct JobSettings {
  std::string jobs;         // --jobs N: local processes
  std::string job_timeout;  // --job-timeout S: seconds
  std::string timings;      // --timings FILE
};

// Registers --jobs, --job-timeout and --timings on cmd and returns its action: builds the plan
// and executes it (or hands it to plan_of).
std::function<int()> planned_action(CLI::App* cmd, std::function<Plan()> make_plan);

// Runs the plan in the mode described above; on the root, finishes it. Returns the exit code
// (0 on the other ranks).
int execute(const Plan& plan, const JobSettings& settings);

// The plan of `odestudy args...`: a planned subcommand's own plan (parsed as the command line
// would), else one job that runs the command in-process with its output captured.
Plan plan_of(const std::vector<std::string>& args);

// The files a command line writes besides stdout (--trajectory, --csv, --surface and the
// triangles beside it, collide's --cut), as named there.
std::vector<std::string> output_files(const std::vector<std::string>& args);

// One plan of several: the jobs of all, needs renumbered. first[k] is the index of plan k's
// first job; finish_part(k, results) finishes plan k with its slice of the results.
struct CombinedPlan {
  Plan plan;  // jobs and run; finish, stopped and the rest are the caller's
  std::shared_ptr<const std::vector<Plan>> parts;
  std::vector<std::size_t> first;
  int finish_part(std::size_t k, std::vector<JobResult>& all, const RunInfo& info) const;
};
CombinedPlan combine(std::vector<Plan> parts);

// The message of the first failed result, or nullopt.
std::optional<std::string> first_failure(const std::vector<JobResult>& results);
// Throws std::runtime_error with the first failure (what the serial run would have thrown).
void throw_on_failure(const std::vector<JobResult>& results);

// Inside a job (a local worker, a rank's computing thread): progress displays stay silent and
// a nested execute runs serially.
bool in_job();

// Runs `exe args...` (posix_spawn, environment without the MPI launcher's variables) with
// stdout into out_path ("": /dev/null) and waits; SIGINT and SIGTERM stop it unless the run is
// finishing (then the child does not see them). Returns its exit code, 128 + signal if killed.
int run_program(const std::string& exe, const std::vector<std::string>& args,
                const std::string& out_path);

// Runs fn with the process's standard output going to path ("": /dev/null); returns its code.
int with_stdout_to(const std::string& path, const std::function<int()>& fn);

}  // namespace odestudy::app
