// odestudy report [--quick] [--out DIR] [--part P]... [--no-render] [--jobs N] [--job-timeout S]
// [--timings FILE]: runs the sweeps and the teaching runs, writes their results as data files
// (the very JSON/CSV that `odestudy convergence|stability|energy|run` print, one schema), then
// renders the Markdown pages and figures from those files with reports/render.py. A figure can
// be redrawn from the data without rerunning anything:
//   /usr/bin/python3 reports/render.py DIR
//
// The parts' commands run as the job layer's jobs (app/jobs.hpp): the sweeps cut into their
// pairs, each teaching run whole, each job in a process of its own (N at a time with --jobs N,
// across the ranks under mpirun), the most costly first by DIR/data/timings.json of the
// previous run. Their results stay in memory until every job has ended; then each command's
// output is written to a staging folder as the command would have written it, and moved into
// place only for the parts without failures: a failed job leaves the previous data of its
// part intact, and the summary names it.
//
// SIGINT or SIGTERM while the jobs run stops the running jobs, leaves the previous report as it
// was, says so in one line and exits with 128 + the signal number (130 for SIGINT); so does a
// rank that dies or hangs, or a job past --job-timeout (exit 1), with the rank and the job
// named. The same command run again makes the whole report. A signal that arrives once the
// jobs are done, while the new data are moved into place and the pages rendered (a few
// seconds), waits for that to finish (the renderer ignores it too), so that a report is never
// left half old and half new.
#include <fmt/format.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>

#include "app/common.hpp"
#include "app/jobs.hpp"
#include "app/report_jobs.hpp"

namespace odestudy::app {

namespace {

namespace fs = std::filesystem;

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

struct ReportFlags {
  bool quick = false, no_render = false;
  std::string out;
  std::vector<std::string> parts;  // --part: only these (empty: all)
};

// The jobs of the named parts (all of them when none is named).
std::vector<Job> selected_parts(std::vector<Job> all, const std::vector<std::string>& parts) {
  if (parts.empty()) return all;
  std::vector<std::string> known;
  for (const Job& j : all)
    if (std::find(known.begin(), known.end(), j.part) == known.end()) known.push_back(j.part);
  for (const std::string& p : parts)
    if (std::find(known.begin(), known.end(), p) == known.end())
      throw UsageError(
          fmt::format("--part: unknown part '{}'; accepted: {}", p, fmt::join(known, ", ")));
  std::erase_if(all, [&](const Job& j) {
    return std::find(parts.begin(), parts.end(), j.part) == parts.end();
  });
  return all;
}

// The report's jobs: those of each part's command (the sweeps cut into their pairs, a run
// whole), one plan; its finish writes what each command would have written into the staging
// folder, moves the data of the parts without failures into place and renders the pages.
Plan report_plan(const ReportFlags& f) {
  const bool quick = f.quick;
  const fs::path dir = f.out.empty() ? fs::path("reports") : fs::path(f.out);
  const fs::path data = dir / "data";
  const fs::path stage = data / fmt::format(".staging.{}", static_cast<long>(::getpid()));
  auto all =
      std::make_shared<const std::vector<Job>>(selected_parts(report_jobs(quick, stage), f.parts));
  std::vector<Plan> parts;
  for (const Job& job : *all) parts.push_back(plan_of(job.args));
  auto combined = std::make_shared<const CombinedPlan>(combine(std::move(parts)));
  Plan plan = combined->plan;
  plan.what = "report";
  plan.isolate = true;  // a job that crashes is a failed part; an interrupt stops the jobs
  plan.timings_file = (data / "timings.json").string();
  plan.prepare = [data] {
    std::error_code ec;
    fs::create_directories(data, ec);
    if (ec)
      throw UsageError(fmt::format("--out: cannot create '{}': {}", data.string(), ec.message()));
    // Staging folders left by an interrupted run are removed.
    for (const auto& entry : fs::directory_iterator(data, ec))
      if (entry.path().filename().string().rfind(".staging.", 0) == 0) fs::remove_all(entry, ec);
  };
  plan.stopped = [dir](const Stop& stop) {
    fmt::print(stderr,
               "report: {}; the previous report in {} is unchanged; run the same command again "
               "to finish it\n",
               stop.cause.empty() ? "interrupted" : stop.cause, dir.string());
    return stop.cause.empty() ? 128 + stop.signal : 1;
  };
  plan.finish = [quick, render = !f.no_render, dir, data, stage, all, combined](
                    std::vector<JobResult>& results, const RunInfo& info) {
    std::error_code ec;
    fs::create_directories(stage, ec);
    // Each command's output, as its child process wrote it before the job layer.
    std::vector<std::string> failed;
    for (std::size_t k = 0; k < all->size(); ++k) {
      const Job& job = (*all)[k];
      int code = 0;
      try {
        code = with_stdout_to(job.output.empty() ? "" : (stage / job.output).string(),
                              [&] { return combined->finish_part(k, results, info); });
      } catch (const std::exception& e) {
        fmt::print(stderr, "odestudy: failed: {}\n", e.what());
        code = 1;
      }
      if (code != 0)
        failed.push_back(fmt::format("{} ({}: exit {})", job.part, fmt::join(job.args, " "), code));
    }
    // Move every staged file that belongs to a part without failures into place.
    auto part_failed = [&](const std::string& part) {
      for (const auto& f : failed)
        if (f.rfind(part + " ", 0) == 0) return true;
      return false;
    };
    for (const auto& job : *all) {
      if (part_failed(job.part)) continue;
      std::vector<std::string> files;
      if (!job.output.empty()) files.push_back(job.output);
      for (const std::string& file : output_files(job.args))
        files.push_back(fs::path(file).filename().string());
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
    fmt::print("report: {} parts, {} jobs in {:.0f} s ({}; scheduled by {}), data in {}\n",
               all->size(), results.size(), info.seconds, info.mode, info.costs, data.string());
    for (const auto& f : failed)
      fmt::print("report: FAILED part {}; its previous data is kept\n", f);
    if (!render) return failed.empty() ? 0 : 1;

    // Render the pages and figures from the data.
    const fs::path script = fs::path(ODESTUDY_SOURCE_DIR) / "reports" / "render.py";
    const int rendered = run_program("/usr/bin/python3", {script.string(), dir.string()}, "");
    if (rendered != 0) {
      fmt::print("report: rendering failed (exit {}): run /usr/bin/python3 {} {} to see why\n",
                 rendered, script.string(), dir.string());
      return 1;
    }
    fmt::print("report: pages in {}\n", (dir / "README.md").string());
    return failed.empty() ? 0 : 1;
  };
  return plan;
}

}  // namespace

Action add_report(CLI::App& app) {
  auto* cmd = app.add_subcommand("report", "Run every study and render the Markdown reports");
  auto f = std::make_shared<ReportFlags>();
  cmd->add_flag("--quick", f->quick, "Reduced sweeps (well under a minute)");
  cmd->add_option("--out", f->out, "Output directory (default: reports)");
  cmd->add_option("--part", f->parts,
                  "Run only this part's jobs (repeatable; the other parts keep their data)");
  cmd->add_flag("--no-render", f->no_render,
                "Write the data only (render later: /usr/bin/python3 reports/render.py DIR)");
  return planned_action(cmd, [f] { return report_plan(*f); });
}

}  // namespace odestudy::app
