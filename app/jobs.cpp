// The job layer (app/jobs.hpp): the options, the choice of mode, the root's run (costs,
// scheduling, timing file, finish), whole commands run in-process with their output captured,
// and the interrupt handler. The local processes are in jobs_local.cpp, the MPI ranks in
// mpi_ranks.cpp.
#include "app/jobs.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <set>

#include "app/cli.hpp"
#include "app/common.hpp"
#include "app/jobs_backend.hpp"
#include "odestudy/problems/network/parallel.hpp"

extern char** environ;

namespace odestudy::app {

namespace {

namespace fs = std::filesystem;

constexpr long kMaxLocalJobs = 1024;
// The static estimate of a whole command (the report's teaching runs take 0.01 to 0.5 s).
constexpr double kWholeCommandCost = 0.5;

// The signal that interrupted the run (0: none), set by the handler.
volatile std::sig_atomic_t g_interrupt = 0;
// Whether an interrupt stops the run (the jobs) or waits (the plan's finish: committing the
// output, rendering).
volatile std::sig_atomic_t g_deferred = 0;
// Inside a job run by a worker (a forked process, a rank's computing thread).
thread_local bool t_in_job = false;
// plan_of's request: the planned action stores its plan here instead of executing it.
std::optional<Plan>* g_capture = nullptr;

std::set<std::string>& planned_names() {
  static std::set<std::string> names;
  return names;
}

extern "C" void on_interrupt(int signo) {
  if (g_interrupt == 0 && g_deferred != 0) {
    static const char note[] =
        "odestudy: interrupt received while the output is written; finishing it first\n";
    [[maybe_unused]] const auto n = ::write(STDERR_FILENO, note, sizeof note - 1);
  }
  g_interrupt = signo;
}

// The MPI rank this process was started as (-1: not by an MPI launcher): Open MPI's mpirun,
// a PMIx launcher (srun --mpi=pmix, prterun) or a PMI one (MPICH's hydra, srun --mpi=pmi2).
int launcher_rank() {
  for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK"})
    if (const char* v = std::getenv(name)) return std::atoi(v);
  return -1;
}

// The environment without the MPI launcher's variables, for programs started from a rank:
// a child that saw them could take itself for a rank of the job.
std::vector<char*> clean_environment() {
  std::vector<char*> env;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string_view v(*e);
    bool launcher = false;
    for (std::string_view prefix : {"OMPI_", "PMIX_", "PMI_", "OPAL_", "PRTE_", "ORTE_", "HYDRA_"})
      launcher = launcher || v.starts_with(prefix);
    if (!launcher) env.push_back(*e);
  }
  env.push_back(nullptr);
  return env;
}

// Waits for the child. While the run is not finishing, an interrupt (which ends a blocking
// waitpid with EINTR) stops it: SIGTERM, then SIGKILL if it is still there after two seconds.
int wait_child(pid_t pid) {
  int status = 0;
  auto stop_requested = [] { return g_interrupt != 0 && g_deferred == 0; };
  while (!stop_requested()) {
    const pid_t r = ::waitpid(pid, &status, 0);
    if (r == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (r < 0 && errno != EINTR) return 127;
  }
  ::kill(pid, SIGTERM);  // a terminal's Ctrl-C has reached the child already; kill(1) has not
  for (int tick = 0; ::waitpid(pid, &status, WNOHANG) == 0; ++tick) {
    if (tick == 40) ::kill(pid, SIGKILL);  // 40 x 50 ms
    const timespec pause{0, 50'000'000};
    ::nanosleep(&pause, nullptr);
  }
  return 128 + g_interrupt;
}

// ---------------------------------------------------------------------------------------------
// Whole commands in-process: `odestudy args...` with stdout and its output files captured.

// The flags whose value is a file the command writes (a new one goes here).
const std::vector<std::string>& output_flags() {
  static const std::vector<std::string> flags = {"--trajectory", "--csv", "--surface", "--cut"};
  return flags;
}

// The arguments that name output files: "--flag path" (the index of path) or "--flag=path";
// and the files a command writes beside one of them, named from it (`run --surface FILE`
// writes FILE.triangles.csv too), with no argument of their own.
struct OutputArg {
  static constexpr std::size_t kBeside = static_cast<std::size_t>(-1);
  std::size_t index = 0;  // kBeside: a file named from the previous one
  std::string prefix;     // "" or "--flag="
  std::string path;
};
std::vector<OutputArg> output_args(const std::vector<std::string>& args) {
  std::vector<OutputArg> out;
  for (std::size_t a = 0; a < args.size(); ++a)
    for (const std::string& flag : output_flags()) {
      const std::size_t before = out.size();
      if (args[a] == flag && a + 1 < args.size()) {
        out.push_back({a + 1, "", args[a + 1]});
      } else if (args[a].starts_with(flag + "=")) {
        out.push_back({a, flag + "=", args[a].substr(flag.size() + 1)});
      }
      if (out.size() > before && flag == "--surface")
        out.push_back({OutputArg::kBeside, "", surface_triangles_path(out.back().path)});
    }
  return out;
}

// The label of a whole command: its arguments, output files by their names only (the same on
// every rank whatever its scratch folder).
std::string command_label(std::vector<std::string> args) {
  for (const OutputArg& o : output_args(args))
    if (o.index != OutputArg::kBeside)
      args[o.index] = o.prefix + fs::path(o.path).filename().string();
  return fmt::format("{}", fmt::join(args, " "));
}

struct Captured {
  int code = 0;
  Bytes out;
  std::vector<std::optional<Bytes>> files;  // in the order of output_args
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

class KeepKernelThreads {
 public:
  KeepKernelThreads() : threads_(kernel_threads()) {}
  ~KeepKernelThreads() { set_kernel_threads(threads_); }
  KeepKernelThreads(const KeepKernelThreads&) = delete;
  KeepKernelThreads& operator=(const KeepKernelThreads&) = delete;

 private:
  int threads_;
};

int run_cli_in_process(const std::vector<std::string>& args) {
  const KeepKernelThreads keep;  // the command sets its own (--threads, default 1)
  std::vector<std::string> argv = {"odestudy"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> pointers;
  for (std::string& a : argv) pointers.push_back(a.data());
  pointers.push_back(nullptr);
  return run_cli(static_cast<int>(argv.size()), pointers.data());
}

// Runs the command in this process, in a scratch folder of its own: its output files go
// there, its stdout to a file; what they hold is the result.
Captured run_captured(const std::vector<std::string>& args) {
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern =
      (fs::path(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") / "odestudy-job-XXXXXX").string();
  if (::mkdtemp(pattern.data()) == nullptr)
    throw std::runtime_error(
        fmt::format("cannot make a scratch folder {}: {}", pattern, std::strerror(errno)));
  const fs::path scratch = pattern;
  struct Remove {
    fs::path dir;
    ~Remove() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } remove{scratch};
  std::vector<std::string> local = args;
  const std::vector<OutputArg> outputs = output_args(args);
  std::vector<fs::path> files;
  for (const OutputArg& o : outputs) {
    files.push_back(scratch / fs::path(o.path).filename());
    if (o.index != OutputArg::kBeside) local[o.index] = o.prefix + files.back().string();
  }
  Captured c;
  const fs::path out = scratch / ".stdout";
  c.code = with_stdout_to(out.string(), [&] { return run_cli_in_process(local); });
  c.out = slurp(out);
  for (const fs::path& f : files)
    c.files.push_back(fs::exists(f) ? std::optional<Bytes>(slurp(f)) : std::nullopt);
  return c;
}

}  // namespace

std::vector<std::string> output_files(const std::vector<std::string>& args) {
  std::vector<std::string> files;
  for (const OutputArg& o : output_args(args)) files.push_back(o.path);
  return files;
}

template <>
struct wire::Fields<Captured> {
  template <class Io>
  static void apply(Io& io, Captured& c) {
    io(c.code, c.out, c.files);
  }
};

namespace {

// The plan of a command the layer cannot cut: one job running it whole.
Plan whole_command(const std::vector<std::string>& args) {
  Plan plan;
  plan.what = args.empty() ? "odestudy" : args.front();
  plan.jobs.push_back({command_label(args), kWholeCommandCost, {}});
  plan.run = [args](std::size_t, const std::vector<const Bytes*>&) {
    return wire::encode(run_captured(args));
  };
  plan.finish = [args](std::vector<JobResult>& results, const RunInfo&) {
    if (!results.front().ok) {
      std::fprintf(stderr, "odestudy: failed: %s\n", results.front().error.c_str());
      return 1;
    }
    const auto c = wire::decode<Captured>(results.front().bytes);
    std::cout.write(c.out.data(), static_cast<std::streamsize>(c.out.size()));
    std::cout.flush();
    const std::vector<OutputArg> outputs = output_args(args);
    for (std::size_t k = 0; k < outputs.size() && k < c.files.size(); ++k) {
      if (!c.files[k]) continue;
      AtomicFile file("output", outputs[k].path);
      file.stream().write(c.files[k]->data(), static_cast<std::streamsize>(c.files[k]->size()));
      file.commit();
    }
    return c.code;
  };
  return plan;
}

// ---------------------------------------------------------------------------------------------
// Costs and the timing file.

struct Costs {
  std::vector<double> cost;
  std::string source;
};

Costs job_costs(const Plan& plan, const std::string& file) {
  Costs c;
  for (const PlanJob& j : plan.jobs) c.cost.push_back(j.cost);
  c.source = "static estimates";
  if (file.empty() || !fs::exists(file)) return c;
  std::map<std::string, double> measured;
  try {
    const auto doc = nlohmann::json::parse(slurp(file));
    for (const auto& j : doc.at("jobs"))
      measured[j.at("label")] = j.at(j.contains("cpu_seconds") ? "cpu_seconds" : "seconds");
  } catch (const std::exception&) {
    c.source = fmt::format("static estimates ({} is not a timing file)", file);
    return c;
  }
  std::size_t found = 0;
  for (std::size_t i = 0; i < plan.jobs.size(); ++i) {
    const auto it = measured.find(plan.jobs[i].label);
    if (it == measured.end()) continue;
    c.cost[i] = it->second;
    ++found;
  }
  if (found == plan.jobs.size()) {
    c.source = fmt::format("the timings of a previous run ({})", file);
  } else if (found > 0) {
    c.source = fmt::format("the timings of a previous run ({}) for {} of {} jobs, static estimates",
                           file, found, plan.jobs.size());
  }
  return c;
}

// The timing file: every job's wall and processor time, when it started and where it ran,
// and the largest job's share of the total (the bound 1 / share on any speed-up).
void write_timings(const std::string& file, const Scheduler& s, const RunInfo& info) {
  const Plan& plan = s.plan();
  const std::vector<JobResult>& results = s.results();
  nlohmann::json jobs = nlohmann::json::array();
  double wall = 0.0, cpu = 0.0;
  std::size_t largest = 0;
  for (std::size_t i = 0; i < results.size(); ++i) {
    wall += results[i].seconds;
    cpu += results[i].cpu_seconds;
    if (results[i].cpu_seconds > results[largest].cpu_seconds) largest = i;
    jobs.push_back({{"label", plan.jobs[i].label},
                    {"seconds", results[i].seconds},
                    {"cpu_seconds", results[i].cpu_seconds},
                    {"start", s.start_of(i)},
                    {"worker", results[i].worker},
                    {"ok", results[i].ok}});
  }
  nlohmann::json doc = {
      {"what", plan.what},   {"mode", info.mode},      {"wall_seconds", info.seconds},
      {"job_seconds", wall}, {"job_cpu_seconds", cpu}, {"costs", info.costs},
      {"jobs", jobs}};
  if (!results.empty())
    doc["largest"] = {{"label", plan.jobs[largest].label},
                      {"cpu_seconds", results[largest].cpu_seconds},
                      {"cpu_share", cpu > 0.0 ? results[largest].cpu_seconds / cpu : 0.0},
                      {"seconds", results[largest].seconds},
                      {"share", wall > 0.0 ? results[largest].seconds / wall : 0.0}};
  AtomicFile out("--timings", file);
  out.stream() << doc.dump(1) << "\n";
  out.commit();
}

int default_stopped(const Plan& plan, const Stop& stop) {
  if (!stop.cause.empty()) {
    std::fprintf(stderr, "odestudy: %s: %s; the run is stopped and nothing was written\n",
                 plan.what.c_str(), stop.cause.c_str());
    return 1;
  }
  std::fprintf(stderr, "odestudy: %s: interrupted; nothing was written\n", plan.what.c_str());
  return 128 + stop.signal;
}

struct Mode {
  int local = 0;         // --jobs N (0: not given)
  double timeout = 0.0;  // --job-timeout (0: none)
};

Mode parse_settings(const JobSettings& s) {
  Mode m;
  if (!s.jobs.empty())
    m.local = static_cast<int>(
        parse_flag("--jobs", s.jobs, ParameterSpec::integer("jobs", 1, 1, kMaxLocalJobs, "")));
  if (!s.job_timeout.empty())
    m.timeout =
        parse_flag("--job-timeout", s.job_timeout, ParameterSpec::positive("job-timeout", 1, ""));
  return m;
}

// The root's run: prepare, schedule with `run_jobs`, then either the plan's finish or, when
// the run stopped early, its stopped handler.
// Signals are caught unless the jobs run serially in this process (then an interrupt ends it
// at once, as it always did).
template <class RunJobs>
int lead(const Plan& plan, const JobSettings& settings, const std::string& mode,
         const RunJobs& run_jobs, MpiRanks* ranks, bool catch_signals = true) {
  if (plan.prepare) plan.prepare();
  const std::string timings = settings.timings.empty() ? plan.timings_file : settings.timings;
  if (!settings.timings.empty()) AtomicFile probe("--timings", timings);  // writable, or exit 2
  const Costs costs = job_costs(plan, timings);
  Scheduler s(plan, costs.cost);
  std::optional<InterruptGuard> guard;
  if (catch_signals) guard.emplace();
  const auto started = Clock::now();
  const std::optional<Stop> stop = run_jobs(s);
  clear_progress();
  if (stop) {
    const int code = plan.stopped ? plan.stopped(*stop) : default_stopped(plan, *stop);
    if (ranks != nullptr && !stop->all_ending) ranks->abort(code);
    if (ranks != nullptr) std::_Exit(code);  // mpirun is ending every rank already
    return code;
  }
  g_deferred = 1;  // from here on the output is written to the end
  const RunInfo info{mode, seconds_since(started), costs.source};
  if (!timings.empty()) write_timings(timings, s, info);
  return plan.finish(s.results(), info);
}

}  // namespace

// ---------------------------------------------------------------------------------------------

Scheduler::Scheduler(const Plan& plan, const std::vector<double>& cost)
    : plan_(plan),
      priority_(cost),
      start_(plan.jobs.size(), 0.0),
      waiting_(plan.jobs.size(), 0),
      started_(plan.jobs.size(), false),
      ended_(plan.jobs.size(), false),
      needed_by_(plan.jobs.size()),
      results_(plan.jobs.size()) {
  for (std::size_t i = 0; i < plan.jobs.size(); ++i)
    for (std::size_t need : plan.jobs[i].needs) {
      if (need >= i) throw std::logic_error("a job needs a later job");
      needed_by_[need].push_back(i);
      ++waiting_[i];
    }
  // Longest chain to the end: the jobs that need i come later, so they are done first.
  for (std::size_t i = plan.jobs.size(); i-- > 0;) {
    double chain = 0.0;
    for (std::size_t d : needed_by_[i]) chain = std::max(chain, priority_[d]);
    priority_[i] = cost[i] + chain;
  }
}

std::optional<std::size_t> Scheduler::next() {
  std::optional<std::size_t> best;
  for (std::size_t i = 0; i < results_.size(); ++i)
    if (!started_[i] && waiting_[i] == 0 && (!best || priority_[i] > priority_[*best])) best = i;
  if (best) begin(*best);
  return best;
}

void Scheduler::begin(std::size_t i) {
  started_[i] = true;
  start_[i] = seconds_since(created_);
}

void Scheduler::done(std::size_t i, JobResult r) {
  const bool ok = r.ok;
  results_[i] = std::move(r);
  started_[i] = true;
  ended_[i] = true;
  ++finished_;
  for (std::size_t d : needed_by_[i]) {
    --waiting_[d];
    if (!ok && !started_[d]) {
      started_[d] = true;
      JobResult failed;
      failed.error = fmt::format("needs {}, which failed: {}", describe(i), results_[i].error);
      done(d, std::move(failed));
    }
  }
}

std::vector<const Bytes*> Scheduler::needs(std::size_t i) const {
  std::vector<const Bytes*> out;
  for (std::size_t need : plan_.jobs[i].needs) out.push_back(&results_[need].bytes);
  return out;
}

std::string Scheduler::describe(std::size_t i) const {
  return fmt::format("job {}/{} ({})", i + 1, results_.size(), plan_.jobs[i].label);
}

namespace {

double thread_cpu_seconds() {
  timespec t{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace

JobResult compute(const Plan& plan, std::size_t i, const std::vector<const Bytes*>& needs) {
  JobResult r;
  const auto started = Clock::now();
  const double cpu = thread_cpu_seconds();
  const bool outer = t_in_job;
  t_in_job = true;
  try {
    r.bytes = plan.run(i, needs);
    r.ok = true;
  } catch (const std::exception& e) {
    r.error = e.what();
  } catch (...) {
    r.error = "an exception that is not a std::exception";
  }
  t_in_job = outer;
  r.seconds = seconds_since(started);
  r.cpu_seconds = thread_cpu_seconds() - cpu;
  return r;
}

int pending_signal() {
  return g_interrupt;
}

InterruptGuard::InterruptGuard() {
  g_interrupt = 0;
  g_deferred = 0;
  struct sigaction action {};
  action.sa_handler = on_interrupt;
  sigemptyset(&action.sa_mask);
  ::sigaction(SIGINT, &action, &old_int_);
  ::sigaction(SIGTERM, &action, &old_term_);
}

InterruptGuard::~InterruptGuard() {
  ::sigaction(SIGINT, &old_int_, nullptr);
  ::sigaction(SIGTERM, &old_term_, nullptr);
  g_deferred = 0;
}

namespace {
bool g_progress_shown = false;
}

void show_progress(const Scheduler& s, std::size_t running, const std::string& label) {
  if (t_in_job || ::isatty(STDERR_FILENO) == 0) return;
  std::fprintf(stderr, "\r\033[K[%s %zu/%zu done, %zu running] %.100s", s.plan().what.c_str(),
               s.finished_count(), s.size(), running, label.c_str());
  std::fflush(stderr);
  g_progress_shown = true;
}

void clear_progress() {
  if (g_progress_shown) std::fputs("\r\033[K", stderr);
  g_progress_shown = false;
}

bool in_job() {
  return t_in_job;
}

bool mpi_launched() {
  return launcher_rank() >= 0;
}

std::function<int()> planned_action(CLI::App* cmd, std::function<Plan()> make_plan) {
  planned_names().insert(cmd->get_name());
  auto s = std::make_shared<JobSettings>();
  cmd->add_option("--jobs", s->jobs,
                  "Run the jobs on N local processes, the most costly first (default: one after "
                  "another in this process; under mpirun the ranks share them)");
  cmd->add_option("--job-timeout", s->job_timeout,
                  "End the run, naming the job, when a job runs longer than S seconds (default: "
                  "no limit)");
  cmd->add_option("--timings", s->timings,
                  "Schedule by the job times in FILE if it exists (a previous run's), and write "
                  "this run's there");
  return [s, make_plan]() {
    // Under mpirun every rank parses the command line; rank 0 alone says what is wrong with it.
    if (g_capture == nullptr && launcher_rank() > 0) {
      try {
        return execute(make_plan(), *s);
      } catch (const UsageError&) {
        return 2;
      }
    }
    return execute(make_plan(), *s);
  };
}

int execute(const Plan& plan, const JobSettings& settings) {
  if (g_capture != nullptr) {
    g_capture->emplace(plan);
    return 0;
  }
  const Mode m = parse_settings(settings);
  // In job order, as the loops before the layer.
  auto serial = [&](Scheduler& s) -> std::optional<Stop> {
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (s.ended(i)) continue;
      s.begin(i);
      s.done(i, compute(plan, i, s.needs(i)));
    }
    return std::nullopt;
  };
  if (in_job()) return lead(plan, {}, "serial", serial, nullptr, false);
  if (mpi_launched()) {
    if (m.local > 1)
      throw UsageError(fmt::format(
          "--jobs: invalid value '{}' under mpirun: each rank runs one job at a time; start more "
          "ranks instead (mpirun -n K)",
          settings.jobs));
    MpiRanks ranks;
    if (ranks.rank() != 0) {
      ranks.serve(plan);
      return 0;
    }
    return lead(
        plan, settings, fmt::format("{} MPI rank{}", ranks.size(), ranks.size() == 1 ? "" : "s"),
        [&](Scheduler& s) { return ranks.lead(s, m.timeout); }, &ranks);
  }
  if (m.local == 0 && !plan.isolate && m.timeout == 0.0)
    return lead(plan, settings, "serial", serial, nullptr, false);
  const int processes = std::max(1, m.local);
  return lead(
      plan, settings, fmt::format("{} local process{}", processes, processes == 1 ? "" : "es"),
      [&](Scheduler& s) { return run_local(s, processes, m.timeout); }, nullptr);
}

Plan plan_of(const std::vector<std::string>& args) {
  if (args.empty() || planned_names().count(args.front()) == 0) return whole_command(args);
  std::optional<Plan> captured;
  {
    std::optional<Plan>* outer = g_capture;
    g_capture = &captured;
    run_cli_in_process(args);
    g_capture = outer;
  }
  return captured ? *captured : whole_command(args);  // a bad command line: its job says so
}

CombinedPlan combine(std::vector<Plan> parts) {
  CombinedPlan c;
  for (const Plan& p : parts) {
    c.first.push_back(c.plan.jobs.size());
    for (PlanJob j : p.jobs) {
      for (std::size_t& need : j.needs) need += c.first.back();
      c.plan.jobs.push_back(std::move(j));
    }
  }
  c.first.push_back(c.plan.jobs.size());
  c.parts = std::make_shared<const std::vector<Plan>>(std::move(parts));
  c.plan.run = [parts = c.parts, first = c.first](std::size_t i,
                                                  const std::vector<const Bytes*>& needs) {
    const auto k =
        static_cast<std::size_t>(std::upper_bound(first.begin(), first.end(), i) - first.begin()) -
        1;
    return (*parts)[k].run(i - first[k], needs);
  };
  return c;
}

int CombinedPlan::finish_part(std::size_t k, std::vector<JobResult>& all,
                              const RunInfo& info) const {
  std::vector<JobResult> mine(std::make_move_iterator(all.begin() + first[k]),
                              std::make_move_iterator(all.begin() + first[k + 1]));
  return (*parts)[k].finish(mine, info);
}

std::optional<std::string> first_failure(const std::vector<JobResult>& results) {
  for (const JobResult& r : results)
    if (!r.ok) return r.error;
  return std::nullopt;
}

void throw_on_failure(const std::vector<JobResult>& results) {
  if (auto e = first_failure(results)) throw std::runtime_error(*e);
}

int with_stdout_to(const std::string& path, const std::function<int()>& fn) {
  std::cout.flush();
  std::fflush(stdout);
  const std::string target = path.empty() ? "/dev/null" : path;
  const int fd = ::open(target.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0)
    throw std::runtime_error(fmt::format("cannot write '{}': {}", target, std::strerror(errno)));
  const int saved = ::dup(STDOUT_FILENO);
  ::dup2(fd, STDOUT_FILENO);
  ::close(fd);
  struct Restore {
    int saved;
    ~Restore() {
      std::cout.flush();
      std::fflush(stdout);
      ::dup2(saved, STDOUT_FILENO);
      ::close(saved);
    }
  } restore{saved};
  return fn();
}

int run_program(const std::string& exe, const std::vector<std::string>& args,
                const std::string& out_path) {
  posix_spawn_file_actions_t files;
  ::posix_spawn_file_actions_init(&files);
  const std::string out = out_path.empty() ? "/dev/null" : out_path;
  ::posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, out.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawnattr_t attr;
  ::posix_spawnattr_init(&attr);
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  ::posix_spawnattr_setsigdefault(&attr, &signals);
  // While the run is finishing the child must not die of an interrupt: it starts with SIGINT
  // and SIGTERM blocked.
  sigset_t mask;
  ::pthread_sigmask(SIG_SETMASK, nullptr, &mask);
  if (g_deferred != 0) {
    sigaddset(&mask, SIGINT);
    sigaddset(&mask, SIGTERM);
  }
  ::posix_spawnattr_setsigmask(&attr, &mask);
  ::posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETSIGMASK);
  std::vector<std::string> argv_text = {exe};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<char*> env = clean_environment();
  // mpirun binds each rank to a core (Open MPI's default for up to 2 ranks) and a child inherits
  // the binding: the renderer would then share rank 0's core while the other cores idle. The
  // child starts free to run on every processor.
  cpu_set_t bound, all;
  const bool affinity = ::pthread_getaffinity_np(::pthread_self(), sizeof bound, &bound) == 0;
  CPU_ZERO(&all);
  for (long cpu = 0; cpu < ::sysconf(_SC_NPROCESSORS_CONF) && cpu < CPU_SETSIZE; ++cpu)
    CPU_SET(static_cast<int>(cpu), &all);
  if (affinity) ::pthread_setaffinity_np(::pthread_self(), sizeof all, &all);
  pid_t pid = 0;
  const int error = ::posix_spawn(&pid, exe.c_str(), &files, &attr, argv.data(), env.data());
  if (affinity) ::pthread_setaffinity_np(::pthread_self(), sizeof bound, &bound);
  ::posix_spawn_file_actions_destroy(&files);
  ::posix_spawnattr_destroy(&attr);
  return error != 0 ? 127 : wait_child(pid);
}

}  // namespace odestudy::app
