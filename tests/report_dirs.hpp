// A report's folder in the tests: a copy of the committed report as the previous one, a
// snapshot of every file, and the data files as two runs must agree on them.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <map>
#include <regex>
#include <string>

#include "processes.hpp"

namespace odestudy::testing {

// A copy of the committed report (pages, data and figures) in a fresh temporary folder.
inline fs::path previous_report(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const fs::path source = fs::path(ODESTUDY_SOURCE_DIR) / "reports";
  fs::create_directories(dir);
  for (const char* part : {"README.md", "convergence.md", "stability.md", "energy.md", "cloth.md",
                           "convergence.numbers.json", "stability.numbers.json",
                           "energy.numbers.json", "cloth.numbers.json", "data", "figures"})
    fs::copy(source / part, dir / part, fs::copy_options::recursive);
  return dir;
}

// Every entry under dir by relative path: a file's bytes, or "<dir>" for a directory.
inline std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    files[fs::relative(e.path(), dir).string()] = e.is_directory() ? "<dir>" : slurp(e.path());
  return files;
}

// The file's bytes with timings blanked: every value, a number or an object of numbers, of a
// key "seconds" or "..._seconds" ("wall_seconds" of runs and sweeps, the mesh's "seconds" and
// "phase_seconds", a problem's detection and response times).
inline std::string without_timings(const std::string& text) {
  static const std::regex timing(R"re("([a-z_]*_)?seconds": (\{[^{}]*\}|[-+0-9.eE]+))re");
  return std::regex_replace(text, timing, R"("$1seconds": -)");
}

// Every file under dir by relative path, with its bytes (wall times blanked), except the two
// that differ between any two runs: meta.json (the date) and timings.json.
inline std::map<std::string, std::string> data_files(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.is_directory() || name == "meta.json" || name == "timings.json") continue;
    files[fs::relative(e.path(), dir).string()] = without_timings(slurp(e.path()));
  }
  return files;
}

}  // namespace odestudy::testing
