// The jobs of `odestudy report`: which runs of the odestudy subcommands feed which page, and
// the data file each writes. The list is separate from the runner (app/cmd_report.cpp), which
// only executes it: a job is a plain `odestudy ...` command line, the very command each page
// prints under the figure it made.
#pragma once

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

}  // namespace odestudy::app
