// Runs the odestudy binary as a user would: exit code, stdout and stderr.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace odestudy::testing {

struct CliOutcome {
  int code = -1;
  std::string out, err;
};

// Runs a shell command line: exit code, stdout and stderr.
inline CliOutcome run_shell(const std::string& command) {
  namespace fs = std::filesystem;
  const fs::path err_file =
      fs::temp_directory_path() / ("odestudy_cli_run_err_" + std::to_string(::getpid()));
  const std::string cmd = command + " 2>" + err_file.string();
  CliOutcome o;
  FILE* pipe = ::popen(cmd.c_str(), "r");
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) o.out.append(buf.data(), n);
  const int status = ::pclose(pipe);
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err_file);
  o.err.assign(std::istreambuf_iterator<char>(in), {});
  fs::remove(err_file);
  return o;
}

inline CliOutcome run_cli(const std::string& args) {
  return run_shell(std::string(ODESTUDY_CLI) + " " + args);
}

}  // namespace odestudy::testing
