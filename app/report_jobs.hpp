// The jobs of `odestudy report`: which runs of the odestudy subcommands feed which page, and
// the data file each writes. The list is separate from the runner (app/cmd_report.cpp), which
// only executes it: a job is a plain `odestudy ...` command line, the very command each page
// prints under the figure it made.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace odestudy::app {

struct Job {
  std::string part;               // which page it feeds
  std::string output;             // file under DIR/data/ that receives stdout ("" = none)
  std::vector<std::string> args;  // odestudy arguments
};

// The report's jobs, their files (--trajectory, --csv) under `data`; --quick: reduced sweeps
// and shorter runs.
std::vector<Job> report_jobs(bool quick, const std::filesystem::path& data);

// The command line a user types for a job: `odestudy ARGS [> OUTPUT]`.
std::string job_command(const Job& job);

// The jobs as the pages print them, with their files relative to the data directory (the
// report writes it as data/jobs.json): [{part, output, args, command}].
nlohmann::json jobs_manifest(bool quick);

}  // namespace odestudy::app
