// odestudy serve [--port P] [--host H] [--open] [--web DIR] [--max-sessions K]
// [--max-particles N]: the interactive page on the real engine (app/serve/server.hpp). Prints
// the URL (with the port chosen when --port 0) and serves until SIGINT or SIGTERM.
#include <fmt/format.h>
#include <pthread.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <unistd.h>
#include <cerrno>
#include <stdexcept>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "app/common.hpp"
#include "app/serve/server.hpp"

extern char** environ;

namespace odestudy::app {

namespace {

// The stop signal's pipe (see run_serve): a handler can reach only a global.
int stop_pipe[2] = {-1, -1};

struct ServeFlags {
  std::string port = "8765", host = "127.0.0.1", web = ODESTUDY_SOURCE_DIR "/web";
  std::string max_sessions = "4", max_particles = "4096";
  bool open = false, exit_with_parent = false;
};

std::string url_of(const std::string& host, int port) {
  const bool ipv6 = host.find(':') != std::string::npos;
  return fmt::format("http://{}{}{}:{}/", ipv6 ? "[" : "", host, ipv6 ? "]" : "", port);
}

// The page's files must be there before anything listens: its three.js comes from npm.
void check_web(const std::string& web) {
  namespace fs = std::filesystem;
  if (!fs::is_regular_file(fs::path(web) / "index.html"))
    throw UsageError(
        fmt::format("--web: '{}' has no index.html; accepted: the web/ folder of "
                    "the odestudy source tree",
                    web));
  const fs::path three = fs::path(web) / "node_modules/three/build/three.module.js";
  if (!fs::is_regular_file(three))
    throw UsageError(
        fmt::format("--web: '{}' is missing; run `npm ci` in {} (scripts/setup-deps.sh does)",
                    three.string(), web));
}

void open_browser(const std::string& url) {
  const char* argv[] = {"xdg-open", url.c_str(), nullptr};
  pid_t pid = 0;
  if (::posix_spawnp(&pid, "xdg-open", nullptr, nullptr, const_cast<char* const*>(argv), environ) !=
      0)
    std::fprintf(stderr, "odestudy serve: --open: could not start xdg-open; open %s yourself\n",
                 url.c_str());
}

int serve(const ServeFlags& f) {
  serve::ServerOptions o;
  o.host = f.host;
  o.port = static_cast<int>(
      parse_flag("--port", f.port, ParameterSpec::integer("port", 8765, 0, 65535, "")));
  o.limits.max_sessions = static_cast<long>(parse_flag(
      "--max-sessions", f.max_sessions, ParameterSpec::integer("max-sessions", 4, 1, 64, "")));
  o.limits.max_particles =
      static_cast<long>(parse_flag("--max-particles", f.max_particles,
                                   ParameterSpec::integer("max-particles", 4096, 2, 1000000, "")));
  o.web_dir = f.web;
  check_web(o.web_dir);

  // SIGINT and SIGTERM stop the server: their handler writes a byte into a pipe that one
  // thread waits on. Not a blocked mask and sigwait(): libraries start threads of their own
  // before main() (OpenBLAS's pool, which CHOLMOD brings in), and a signal that lands on one of
  // those, unblocked there, would end the process by its default action.
  if (::pipe(stop_pipe) != 0) throw std::runtime_error("odestudy serve: pipe() failed");
  struct sigaction action {};
  action.sa_handler = [](int) {
    const char byte = 1;
    [[maybe_unused]] const ssize_t n = ::write(stop_pipe[1], &byte, 1);
  };
  sigemptyset(&action.sa_mask);
  ::sigaction(SIGINT, &action, nullptr);
  ::sigaction(SIGTERM, &action, nullptr);
  // The parent's end sends SIGTERM, which stops the server as above.
  if (f.exit_with_parent) ::prctl(PR_SET_PDEATHSIG, SIGTERM);

  serve::Server server(o);
  const int port = server.bind();
  const std::string url = url_of(o.host, port);
  std::printf("odestudy serve: %s (Ctrl-C stops it)\n", url.c_str());
  std::fflush(stdout);
  if (f.open) open_browser(url);

  std::thread waiter([&] {
    char byte = 0;
    while (::read(stop_pipe[0], &byte, 1) < 0 && errno == EINTR) {
    }
    server.stop();
  });
  server.run();
  // run() ends through stop(); should it end otherwise, wake the waiter.
  const char byte = 0;
  [[maybe_unused]] const ssize_t n = ::write(stop_pipe[1], &byte, 1);
  waiter.join();
  std::printf("odestudy serve: stopped\n");
  return 0;
}

}  // namespace

Action add_serve(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "serve", "Serve the interactive page: the engine's integrators live in a browser");
  auto f = std::make_shared<ServeFlags>();
  cmd->add_option("--port", f->port, "TCP port (default 8765; 0: any free port, printed)");
  cmd->add_option("--host", f->host, "Address to listen on (default 127.0.0.1: this machine only)");
  cmd->add_flag("--open", f->open, "Open the page in the desktop's browser (xdg-open)");
  cmd->add_flag("--exit-with-parent", f->exit_with_parent,
                "Stop when the process that started it ends, however it ends (scripts, tests)");
  cmd->add_option("--web", f->web, "The page's folder (default: web/ of the source tree)");
  cmd->add_option("--max-sessions", f->max_sessions,
                  "Simulations at once, one per open page (1..64, default 4)");
  cmd->add_option("--max-particles", f->max_particles,
                  "Largest problem a page may start, in particles (default 4096: cloth n <= 64)");
  return [f]() { return serve(*f); };
}

}  // namespace odestudy::app
