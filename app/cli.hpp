// The odestudy command line as a function, so that the executable and the fuzz target run the
// same code: parses argv, runs the chosen subcommand and returns the process exit code.
#pragma once

namespace odestudy::app {

// Exit codes: 0 success (also --help), 2 a bad command line (one line on stderr,
// "odestudy: error: ..."), 1 a run that failed for another reason ("odestudy: failed: ...").
// Global options, before the subcommand: --threads N (the kernel thread count, 1..64).
int run_cli(int argc, char** argv);

}  // namespace odestudy::app
