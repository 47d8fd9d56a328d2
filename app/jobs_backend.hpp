// The parts of the job layer (app/jobs.hpp) shared by its modes: the scheduler, running one
// job, the interrupt flag, and the MPI ranks (app/mpi_ranks.cpp, or app/mpi_none.cpp when
// built without MPI).
#pragma once

#include <signal.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "app/jobs.hpp"
#include "app/wire.hpp"

namespace odestudy::app {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// Which jobs are ready, which is the most costly, what their results are. A job whose need
// failed fails without running.
class Scheduler {
 public:
  // cost[i]: the job's expected time; its priority adds the longest chain of jobs that need it.
  Scheduler(const Plan& plan, const std::vector<double>& cost);

  // The highest-priority job whose needs are done and that has not started, now started;
  // nullopt if none.
  std::optional<std::size_t> next();
  // Starts job i out of turn (the serial run goes in job order).
  void begin(std::size_t i);
  // When job i started, in seconds since the scheduler was made.
  double start_of(std::size_t i) const { return start_[i]; }
  void done(std::size_t i, JobResult r);
  bool finished() const { return finished_ == results_.size(); }
  bool ended(std::size_t i) const { return ended_[i]; }
  std::size_t size() const { return results_.size(); }
  std::size_t finished_count() const { return finished_; }
  const Plan& plan() const { return plan_; }
  std::vector<const Bytes*> needs(std::size_t i) const;
  // "job 12/130 (convergence cloth rk4)"
  std::string describe(std::size_t i) const;
  std::vector<JobResult>& results() { return results_; }
  const std::vector<JobResult>& results() const { return results_; }

 private:
  const Plan& plan_;
  Clock::time_point created_ = Clock::now();
  std::vector<double> priority_, start_;
  std::vector<int> waiting_;  // unfinished needs
  std::vector<bool> started_, ended_;
  std::vector<std::vector<std::size_t>> needed_by_;
  std::vector<JobResult> results_;
  std::size_t finished_ = 0;
};

// Runs job i in this process: its time, its result or the exception's message.
JobResult compute(const Plan& plan, std::size_t i, const std::vector<const Bytes*>& needs);

// Catches SIGINT and SIGTERM for the lifetime of the object (without SA_RESTART, so that a
// blocking call returns EINTR): pending_signal() says which came. Restores the previous actions.
class InterruptGuard {
 public:
  InterruptGuard();
  ~InterruptGuard();
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

// The signal that interrupted the run (0: none), while an InterruptGuard is installed.
int pending_signal();

// The progress line of the root on a terminal: "[report 12/130, 2 running] label".
void show_progress(const Scheduler& s, std::size_t running, const std::string& label);
void clear_progress();

// Local mode: every job in a forked process, at most `processes` at a time.
std::optional<Stop> run_local(Scheduler& s, int processes, double timeout);

// MPI mode.
bool mpi_launched();  // started by mpirun/srun (the launcher's variables are set)
class MpiRanks {
 public:
  MpiRanks();   // MPI_Init_thread
  ~MpiRanks();  // MPI_Finalize
  MpiRanks(const MpiRanks&) = delete;
  MpiRanks& operator=(const MpiRanks&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }
  // Rank 0: hands the jobs out (computing on a thread of its own too) until all have ended or
  // the run must stop.
  std::optional<Stop> lead(Scheduler& s, double timeout);
  // The other ranks: compute what rank 0 sends until it says stop.
  void serve(const Plan& plan);
  // Ends every rank (after a stop); does not return.
  [[noreturn]] void abort(int code);

 private:
  int rank_ = 0, size_ = 1;
};

template <>
struct wire::Fields<JobResult> {
  template <class Io>
  static void apply(Io& io, JobResult& r) {
    io(r.ok, r.bytes, r.error, r.seconds, r.cpu_seconds, r.worker);
  }
};

}  // namespace odestudy::app
