// Processes of the tests: the process tree from /proc, and starting odestudy (or mpirun
// odestudy) with a time limit and no process left behind: the test process becomes a child
// subreaper, so that the ranks of an mpirun it started stay its descendants even when mpirun
// itself dies, and whatever is still running when a command ends (or is given up) is killed
// and reaped.
#pragma once

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace odestudy::testing {

namespace fs = std::filesystem;

// A file's bytes ("" when it cannot be read, as /proc/PID/... of a process that just ended).
inline std::string slurp(const fs::path& p) {
  try {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), {}};
  } catch (const std::exception&) {
    return "";
  }
}

// pid -> parent pid of every process, from /proc/*/stat.
inline std::map<pid_t, pid_t> parents() {
  std::map<pid_t, pid_t> out;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string stat = slurp(e.path() / "stat");
    const auto close = stat.rfind(')');  // "pid (comm) state ppid ..."
    if (close == std::string::npos) continue;
    char state = 0;
    long ppid = 0;
    if (std::sscanf(stat.c_str() + close + 1, " %c %ld", &state, &ppid) == 2 && state != 'Z')
      out[static_cast<pid_t>(std::stol(name))] = static_cast<pid_t>(ppid);
  }
  return out;
}

// Every live descendant of pid.
inline std::set<pid_t> descendants(pid_t pid) {
  const auto parent = parents();
  std::set<pid_t> out = {pid};
  for (bool grew = true; grew;) {
    grew = false;
    for (const auto& [p, pp] : parent)
      if (out.count(pp) && !out.count(p)) grew = out.insert(p).second || grew;
  }
  out.erase(pid);
  return out;
}

// The value of an environment variable of a process ("" if unset or unreadable).
inline std::string environment_of(pid_t pid, const std::string& name) {
  const std::string env = slurp(fs::path("/proc") / std::to_string(pid) / "environ");
  std::istringstream in(env);
  for (std::string entry; std::getline(in, entry, '\0');)
    if (entry.rfind(name + "=", 0) == 0) return entry.substr(name.size() + 1);
  return "";
}

// user + system CPU seconds of a process (0 if gone).
inline double cpu_seconds(pid_t pid) {
  const std::string stat = slurp(fs::path("/proc") / std::to_string(pid) / "stat");
  const auto close = stat.rfind(')');
  if (close == std::string::npos) return 0.0;
  std::istringstream in(stat.substr(close + 2));
  std::string field;
  std::vector<std::string> f;
  while (in >> field) f.push_back(field);
  if (f.size() < 13) return 0.0;  // fields 14 and 15 of stat: utime, stime (after pid, comm)
  return static_cast<double>(std::stol(f[11]) + std::stol(f[12])) /
         static_cast<double>(::sysconf(_SC_CLK_TCK));
}

// Processor time of the thread of `pid` named `name` (its comm), 0 while there is none.
inline double thread_cpu_seconds(pid_t pid, const std::string& name) {
  std::error_code ec;
  const fs::path tasks = fs::path("/proc") / std::to_string(pid) / "task";
  for (const auto& task : fs::directory_iterator(tasks, ec)) {
    std::string comm = slurp(task.path() / "comm");
    while (!comm.empty() && comm.back() == '\n') comm.pop_back();
    if (comm == name) return cpu_seconds(static_cast<pid_t>(std::stol(task.path().filename())));
  }
  return 0.0;
}

// Kills every descendant of this process and reaps them; returns how many there were. A process
// already ending when the command returns (an MPI daemon or rank torn down just after mpirun's
// exit: slower under the sanitizers on a loaded machine) gets up to 2 s to end on its own; what
// is still there then is a leftover.
inline std::size_t kill_leftovers() {
  std::set<pid_t> left = descendants(::getpid());
  for (int i = 0; i < 100 && !left.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    while (::waitpid(-1, nullptr, WNOHANG) > 0) {
    }
    left = descendants(::getpid());
  }
  for (pid_t p : left) ::kill(p, SIGKILL);
  for (pid_t p : left) ::waitpid(p, nullptr, 0);
  while (::waitpid(-1, nullptr, WNOHANG) > 0) {
  }
  return left.size();
}

struct Outcome {
  int code = -1;  // exit code; -1: killed by a signal or given up
  std::string out, err;
  double seconds = 0.0;
  std::size_t leftovers = 0;  // processes still running when it ended (killed)
};

// The command in argv (argv[0] a path), with extra environment variables, stdout and stderr
// into files. While it runs, watch(pid) is called every 20 ms (it may return false to stop
// watching). After `limit` seconds it and all its descendants are killed.
inline Outcome run_process(const std::vector<std::string>& argv,
                           const std::vector<std::string>& env = {}, double limit = 240.0,
                           const std::function<bool(pid_t)>& watch = {}) {
  static const bool subreaper = ::prctl(PR_SET_CHILD_SUBREAPER, 1) == 0;
  EXPECT_TRUE(subreaper);
  const fs::path base =
      fs::temp_directory_path() / ("odestudy_jobs_test_" + std::to_string(::getpid()));
  const std::string out_file = base.string() + ".out", err_file = base.string() + ".err";
  const auto started = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::freopen(out_file.c_str(), "w", stdout);
    std::freopen(err_file.c_str(), "w", stderr);
    for (const std::string& e : env) ::putenv(const_cast<char*>(e.c_str()));
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  Outcome o;
  int status = 0;
  bool watching = static_cast<bool>(watch);
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count() > limit) {
      ADD_FAILURE() << argv[0] << " did not end within " << limit << " s";
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      status = -1;
      break;
    }
    if (watching) watching = watch(pid);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (status != -1 && WIFEXITED(status)) o.code = WEXITSTATUS(status);
  o.leftovers = kill_leftovers();
  o.out = slurp(out_file);
  o.err = slurp(err_file);
  fs::remove(out_file);
  fs::remove(err_file);
  return o;
}

inline std::vector<std::string> words(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> w;
  for (std::string s; in >> s;) w.push_back(s);
  return w;
}

// odestudy with these arguments (split at spaces).
inline Outcome run_odestudy(const std::string& args, double limit = 240.0) {
  std::vector<std::string> argv = {ODESTUDY_CLI};
  for (std::string& w : words(args)) argv.push_back(std::move(w));
  return run_process(argv, {}, limit);
}

}  // namespace odestudy::testing
