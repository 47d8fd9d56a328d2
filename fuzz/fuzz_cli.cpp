// libFuzzer target: the `odestudy run` command line, from parsing to a short run.
//
// The input is split into arguments on NUL and newline and run as
//   odestudy run <arguments...> --max-steps 100
// through odestudy::app::run_cli, the function behind the executable. Checked on every input,
// beyond the sanitizers' own checks (no crash, no leak, no undefined behaviour):
//   - the exit code is 0 or 2 (1, "failed", is for runs that fail for reasons outside the
//     command line; a command line reaching it is a bug);
//   - exit 2 prints exactly one line, "odestudy: error: ...", on stderr;
//   - exit 0 prints nothing on stderr.
// A violation prints the arguments and aborts, which libFuzzer records as a crash.
//
// Skipped (run as no-ops): inputs that would write files (--trajectory), that set --max-steps
// themselves or --threads, and those whose work the step cap does not bound: the parameters
// in kCaps (cloth size, iteration caps) above the cap given there, and the cloth without an
// explicit small n (its default, n = 10, makes a Newton run of 100 steps take minutes under
// the sanitizers). Their ranges are the program's; the fuzz target keeps one run short.
//
// At exit the target prints how many inputs it ran and how they ended.
#include <sanitizer/common_interface_defs.h>
#include <sys/mman.h>
#include <unistd.h>

#include <charconv>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "app/cli.hpp"

namespace {

constexpr std::size_t kMaxArguments = 64;
constexpr const char* kStepCap = "100";

// Parameters and options (--set / --opt name=value) whose value multiplies the work of one step.
struct Cap {
  std::string_view name;
  double max;
};
constexpr Cap kCaps[] = {
    {"n", 3},              // cloth particles per side: n^2 particles
    {"points", 50},        // copies of the rotating field (its ensemble of initial states)
    {"iterations", 50},    // constraint projection sweeps per step
    {"cg_max_iter", 200},  // CG iterations per step
    {"newton_max", 50},    // Newton iterations per step
    {"max_steps", 500},    // CVODE/ARKODE internal steps per output step
};

struct Streams {
  int err = -1;       // the process's stderr, where findings and statistics go
  int captured = -1;  // an anonymous file that stands in for stderr during a run
};
Streams streams;

struct Stats {
  long inputs = 0, skipped = 0, ok = 0, rejected = 0;
} stats;

void print_stats() {
  dprintf(streams.err,
          "fuzz_cli: %ld inputs: %ld run (%ld exit 0, %ld exit 2 rejected), %ld skipped\n",
          stats.inputs, stats.ok + stats.rejected, stats.ok, stats.rejected, stats.skipped);
}

std::vector<std::string> split(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> args(1);
  for (std::size_t i = 0; i < size; ++i) {
    const char c = static_cast<char>(data[i]);
    if (c == '\0' || c == '\n') {
      args.emplace_back();
    } else {
      args.back() += c;
    }
  }
  if (args.back().empty()) args.pop_back();
  return args;
}

bool starts_with(std::string_view s, std::string_view prefix) {
  return s.substr(0, prefix.size()) == prefix;
}

// Whether the arguments stay inside what one fuzz input may do (see the file comment).
bool admissible(const std::vector<std::string>& args) {
  if (args.size() > kMaxArguments) return false;
  bool cloth = false, sized = false;
  for (std::string_view a : args) {
    if (a == "cloth" || a == "--problem=cloth") cloth = true;
    if (starts_with(a, "--traj") || starts_with(a, "--max-steps") || starts_with(a, "--threads"))
      return false;
    for (std::string_view prefix : {"--set=", "--opt="})
      if (starts_with(a, prefix)) a.remove_prefix(prefix.size());
    const auto eq = a.find('=');
    if (eq == std::string_view::npos) continue;
    const std::string_view name = a.substr(0, eq), value = a.substr(eq + 1);
    for (const Cap& cap : kCaps) {
      double v = 0;
      const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
      if (name != cap.name || ec != std::errc() || ptr != value.data() + value.size()) continue;
      if (!(v <= cap.max)) return false;
      if (name == "n") sized = true;
    }
  }
  return !cloth || sized;
}

std::string captured_text() {
  std::string text;
  char buf[4096];
  ssize_t n = 0;
  off_t at = 0;
  while ((n = pread(streams.captured, buf, sizeof buf, at)) > 0) {
    text.append(buf, static_cast<std::size_t>(n));
    at += n;
  }
  return text;
}

[[noreturn]] void violation(const std::vector<std::string>& args, int code, const std::string& err,
                            const char* what) {
  dprintf(streams.err, "fuzz_cli: contract violated: %s\n  exit code %d\n  arguments:", what, code);
  for (const auto& a : args) dprintf(streams.err, " '%s'", a.c_str());
  dprintf(streams.err, "\n  stderr: %s\n", err.c_str());
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  // stdout (the runs' reports) is discarded; stderr is replaced by an anonymous file during
  // each run and read back, while sanitizer reports and findings go to the real stderr.
  streams.err = dup(STDERR_FILENO);
  streams.captured = memfd_create("odestudy_fuzz_stderr", 0);
  if (streams.err < 0 || streams.captured < 0 ||
      std::freopen("/dev/null", "w", stdout) == nullptr) {
    std::perror("fuzz_cli: setting up the streams");
    std::exit(1);
  }
  __sanitizer_set_report_fd(reinterpret_cast<void*>(static_cast<std::intptr_t>(streams.err)));
  std::atexit(print_stats);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ++stats.inputs;
  std::vector<std::string> args = split(data, size);
  if (!admissible(args)) {
    ++stats.skipped;
    return 0;
  }
  std::vector<std::string> argv_text = {"odestudy", "run"};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  argv_text.insert(argv_text.end(), {"--max-steps", kStepCap});
  std::vector<char*> argv;
  for (auto& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);

  std::fflush(stderr);
  if (ftruncate(streams.captured, 0) != 0 || lseek(streams.captured, 0, SEEK_SET) != 0 ||
      dup2(streams.captured, STDERR_FILENO) < 0) {
    std::perror("fuzz_cli: capturing stderr");
    std::abort();
  }
  const int code = odestudy::app::run_cli(static_cast<int>(argv.size()) - 1, argv.data());
  std::cout.flush();
  std::fflush(stdout);
  std::fflush(stderr);
  dup2(streams.err, STDERR_FILENO);
  const std::string err = captured_text();

  if (code == 0) {
    ++stats.ok;
    if (!err.empty()) violation(args, code, err, "exit 0 with output on stderr");
  } else if (code == 2) {
    ++stats.rejected;
    if (!starts_with(err, "odestudy: error: ") || err.find('\n') != err.size() - 1)
      violation(args, code, err, "exit 2 without exactly one line 'odestudy: error: ...'");
  } else {
    violation(args, code, err, "exit code other than 0 and 2");
  }
  return 0;
}
