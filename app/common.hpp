// Shared pieces of the odestudy subcommands: usage errors (exit code 2, one line), flag
// parsing with the same validation as parameters, problem/integrator construction from
// flags, and atomic output files.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <fstream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy::app {

// A bad command line: main() prints "odestudy: error: <what>" and exits with code 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Validates the text of a numeric flag against spec; the message names the flag.
double parse_flag(const std::string& flag, const std::string& text, const ParameterSpec& spec);

// The problem named by --problem with the --set assignments applied.
std::unique_ptr<Problem> problem_from_flags(const std::string& name,
                                            const std::vector<std::string>& sets);

// The integrator's options from --opt name=value (and --rtol/--atol when given).
Parameters integrator_options(const IntegratorEntry& entry, const std::vector<std::string>& opts,
                              const std::string& rtol, const std::string& atol);
const IntegratorEntry& integrator_from_flag(const std::string& name);

// A file written completely or not at all: the text goes to "<path>.tmp.<pid>" and is
// renamed into place by commit(); a destroyed, uncommitted file is removed.
class AtomicFile {
 public:
  // Throws UsageError naming the flag when the path cannot be written.
  AtomicFile(std::string flag, std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  std::ofstream& stream() { return out_; }
  void commit();

 private:
  std::string flag_, path_, tmp_;
  std::ofstream out_;
  bool committed_ = false;
};

// The triangles beside `odestudy run --surface FILE`: FILE with its extension replaced by
// ".triangles.csv" (surface.csv -> surface.triangles.csv, surface -> surface.triangles.csv).
std::string surface_triangles_path(const std::string& surface_path);

nlohmann::json parameters_json(const Parameters& p);

// A number for JSON output; null when absent or not finite (JSON has no NaN or infinity).
nlohmann::json json_number(const std::optional<double>& v);

// A problem's work counters (Problem::work_counters()) as {name: value}; {} when it has none.
nlohmann::json work_counters_json(const std::vector<WorkCounter>& counters);

// What `odestudy list --json` prints: {"problems": [...], "integrators": [...]}.
nlohmann::json list_json();

// Subcommands: each registers its options on app and returns the action to run.
using Action = std::function<int()>;
Action add_list(CLI::App& app);
Action add_run(CLI::App& app);
Action add_convergence(CLI::App& app);
Action add_stability(CLI::App& app);
Action add_energy(CLI::App& app);
Action add_report(CLI::App& app);
Action add_serve(CLI::App& app);
Action add_mesh(CLI::App& app);
Action add_collide(CLI::App& app);

}  // namespace odestudy::app
