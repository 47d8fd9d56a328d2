// odestudy report [--quick] [--out DIR]: runs the sweeps and the teaching runs, writes their
// results as data files (the very JSON/CSV that `odestudy convergence|stability|energy|run`
// print, one schema), then renders the Markdown pages and figures from those files with
// reports/render.py. A figure can be redrawn from the data without rerunning anything:
//   /usr/bin/python3 reports/render.py DIR
//
// Every job writes to a temporary file that replaces the previous one only when the job
// succeeds: a failed job leaves the previous data of that part intact, and the summary names
// it.
//
// SIGINT or SIGTERM while the jobs run stops the running job, removes the staged files,
// leaves the previous report as it was, says so in one line and exits with 128 + the signal
// number (130 for SIGINT); the same command run again makes the whole report. A signal that
// arrives once the jobs are done, while the new data are moved into place and the pages
// rendered (a few seconds), waits for that to finish (the renderer ignores it too), so that a
// report is never left half old and half new.
#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/utsname.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "app/common.hpp"
#include "app/report_jobs.hpp"

namespace odestudy::app {

namespace {

namespace fs = std::filesystem;

std::string self_path() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("odestudy") : p.string();
}

// The signal that interrupted the report (0: none), set by the handler.
volatile std::sig_atomic_t g_interrupt = 0;
// Whether an interrupt stops the running job (the jobs phase) or waits (committing, rendering).
volatile std::sig_atomic_t g_deferred = 0;

extern "C" void on_interrupt(int signo) {
  if (g_interrupt == 0 && g_deferred != 0) {
    static const char note[] =
        "report: interrupt received while the new report is written; finishing it first\n";
    [[maybe_unused]] const auto n = ::write(STDERR_FILENO, note, sizeof note - 1);
  }
  g_interrupt = signo;
}

// Catches SIGINT and SIGTERM for the lifetime of the object; restores the previous actions.
class InterruptGuard {
 public:
  InterruptGuard() {
    struct sigaction action {};
    action.sa_handler = on_interrupt;
    sigemptyset(&action.sa_mask);
    ::sigaction(SIGINT, &action, &old_int_);
    ::sigaction(SIGTERM, &action, &old_term_);
  }
  ~InterruptGuard() {
    ::sigaction(SIGINT, &old_int_, nullptr);
    ::sigaction(SIGTERM, &old_term_, nullptr);
  }
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

// Waits for the child. In the jobs phase an interrupt (which ends a blocking waitpid with
// EINTR: the handler is installed without SA_RESTART) ends the child: SIGTERM, then SIGKILL
// if it is still there after two seconds.
int wait_child(pid_t pid) {
  int status = 0;
  auto stop_requested = [] { return g_interrupt != 0 && g_deferred == 0; };
  while (!stop_requested()) {
    const pid_t r = ::waitpid(pid, &status, 0);
    if (r == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (r < 0 && errno != EINTR) return 127;
  }
  ::kill(pid, SIGTERM);  // a terminal's Ctrl-C has reached the job already; kill(1) has not
  for (int tick = 0; ::waitpid(pid, &status, WNOHANG) == 0; ++tick) {
    if (tick == 40) ::kill(pid, SIGKILL);  // 40 x 50 ms
    const timespec pause{0, 50'000'000};
    ::nanosleep(&pause, nullptr);
  }
  return 128 + g_interrupt;
}

// Runs `odestudy args...` with stdout into `out_path` (if any); returns the exit code.
int run_child(const std::string& exe, const std::vector<std::string>& args,
              const std::string& out_path) {
  const pid_t pid = ::fork();
  if (pid < 0) return 127;
  if (pid == 0) {
    // A job dies of an interrupt; once the jobs are done (g_deferred, as forked), the
    // renderer ignores it and finishes the pages.
    const auto action = g_deferred != 0 ? SIG_IGN : SIG_DFL;
    ::signal(SIGINT, action);
    ::signal(SIGTERM, action);
    if (!out_path.empty()) {
      const int fd = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd < 0) ::_exit(126);
      ::dup2(fd, STDOUT_FILENO);
      ::close(fd);
    } else {
      const int fd = ::open("/dev/null", O_WRONLY);
      ::dup2(fd, STDOUT_FILENO);
      ::close(fd);
    }
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(exe.c_str()));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
  return wait_child(pid);
}

std::string read_first_line(const std::string& cmd) {
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return "";
  char buf[512] = {0};
  std::string line = std::fgets(buf, sizeof buf, p) ? buf : "";
  ::pclose(p);
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
  return line;
}

nlohmann::json machine_json(bool quick, const std::vector<std::string>& failed) {
  utsname u{};
  ::uname(&u);
  std::string cpu;
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line);)
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  const std::time_t now = std::time(nullptr);
  char date[64];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  auto pkg = [](const char* name) {
    return read_first_line(fmt::format("dpkg-query -W -f='${{Version}}' {} 2>/dev/null", name));
  };
  return {{"date", date},
          {"quick", quick},
          {"machine", fmt::format("{} {} {}", u.sysname, u.release, u.machine)},
          {"cpu", cpu},
          {"cores", ::sysconf(_SC_NPROCESSORS_ONLN)},
          {"compiler", __VERSION__},
          {"versions",
           {{"eigen", pkg("libeigen3-dev")},
            {"sundials", pkg("libsundials-dev")},
            {"boost", pkg("libboost-dev")},
            {"spectra", pkg("libspectra-dev")},
            {"fmt", pkg("libfmt-dev")},
            {"nlohmann-json", pkg("nlohmann-json3-dev")},
            {"cli11", pkg("libcli11-dev")},
            {"matplotlib", pkg("python3-matplotlib")}}},
          {"failed_parts", failed}};
}

int report(bool quick, const std::string& out) {
  const fs::path dir = out.empty() ? fs::path("reports") : fs::path(out);
  const fs::path data = dir / "data";
  std::error_code ec;
  fs::create_directories(data, ec);
  if (ec)
    throw UsageError(fmt::format("--out: cannot create '{}': {}", data.string(), ec.message()));
  // Stage each job's output beside its final name; rename on success only. Staging folders
  // left by an interrupted run are removed.
  for (const auto& entry : fs::directory_iterator(data, ec))
    if (entry.path().filename().string().rfind(".staging.", 0) == 0) fs::remove_all(entry, ec);
  const fs::path stage = data / fmt::format(".staging.{}", static_cast<long>(::getpid()));
  fs::create_directories(stage, ec);
  const std::string exe = self_path();
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  const auto all = report_jobs(quick, stage);
  std::vector<std::string> failed;
  const auto start = std::chrono::steady_clock::now();
  const InterruptGuard guard;
  g_interrupt = 0;
  g_deferred = 0;
  for (std::size_t i = 0; i < all.size() && g_interrupt == 0; ++i) {
    const Job& job = all[i];
    if (tty)
      fmt::print(stderr, "[report {}/{}] {}: {}\n", i + 1, all.size(), job.part,
                 fmt::join(job.args.begin(),
                           job.args.begin() + std::min<std::size_t>(5, job.args.size()), " "));
    const std::string tmp = job.output.empty() ? "" : (stage / job.output).string();
    const int code = run_child(exe, job.args, tmp);
    if (code != 0) {
      failed.push_back(fmt::format("{} ({}: exit {})", job.part, fmt::join(job.args, " "), code));
      continue;
    }
  }
  if (g_interrupt != 0) {
    fs::remove_all(stage, ec);
    fmt::print(stderr,
               "report: interrupted; the previous report in {} is unchanged; run the same "
               "command again to finish it\n",
               dir.string());
    return 128 + g_interrupt;
  }
  g_deferred = 1;  // from here on the report is written to the end
  // Move every staged file that belongs to a part without failures into place.
  auto part_failed = [&](const std::string& part) {
    for (const auto& f : failed)
      if (f.rfind(part + " ", 0) == 0) return true;
    return false;
  };
  for (const auto& job : all) {
    if (part_failed(job.part)) continue;
    std::vector<std::string> files;
    if (!job.output.empty()) files.push_back(job.output);
    for (std::size_t a = 0; a + 1 < job.args.size(); ++a)
      if (job.args[a] == "--trajectory" || job.args[a] == "--csv")
        files.push_back(fs::path(job.args[a + 1]).filename().string());
    for (const auto& f : files)
      if (fs::exists(stage / f)) fs::rename(stage / f, data / f, ec);
  }
  fs::remove_all(stage, ec);
  {
    AtomicFile meta("--out", (data / "meta.json").string());
    meta.stream() << machine_json(quick, failed).dump(2) << "\n";
    meta.commit();
  }
  {
    // The command of every job, as the pages print it under the figures its data made.
    AtomicFile manifest("--out", (data / "jobs.json").string());
    manifest.stream() << jobs_manifest(quick).dump(2) << "\n";
    manifest.commit();
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  fmt::print("report: {} jobs in {:.0f} s, data in {}\n", all.size(), seconds, data.string());
  for (const auto& f : failed) fmt::print("report: FAILED part {}; its previous data is kept\n", f);

  // Render the pages and figures from the data.
  const fs::path script = fs::path(ODESTUDY_SOURCE_DIR) / "reports" / "render.py";
  const int rendered = run_child("/usr/bin/python3", {script.string(), dir.string()}, "");
  if (rendered != 0) {
    fmt::print("report: rendering failed (exit {}): run /usr/bin/python3 {} {} to see why\n",
               rendered, script.string(), dir.string());
    return 1;
  }
  fmt::print("report: pages in {}\n", (dir / "README.md").string());
  return failed.empty() ? 0 : 1;
}

}  // namespace

Action add_report(CLI::App& app) {
  auto* cmd = app.add_subcommand("report", "Run every study and render the Markdown reports");
  auto quick = std::make_shared<bool>(false);
  auto out = std::make_shared<std::string>();
  cmd->add_flag("--quick", *quick, "Reduced sweeps (well under a minute)");
  cmd->add_option("--out", *out, "Output directory (default: reports)");
  return [quick, out]() { return report(*quick, *out); };
}

}  // namespace odestudy::app
