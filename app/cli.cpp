// odestudy: the command line. One thin file per subcommand (cmd_*.cpp); this file wires them
// and turns bad input into exit code 2 with one line on stderr.
#include "app/cli.hpp"

#include <cstdio>

#include "app/common.hpp"
#include "odestudy/problems/network/parallel.hpp"

namespace odestudy::app {

namespace {

constexpr long kMaxThreads = 64;

}  // namespace

int run_cli(int argc, char** argv) {
  CLI::App app{"odestudy: time integrators on mass-spring systems, measured"};
  app.require_subcommand(1);
  std::string threads;
  app.add_option("--threads", threads,
                 "Threads of the spring-network kernels and CG products (1..64, default 1; at "
                 "most the number of processors is used)");
  std::vector<std::pair<CLI::App*, Action>> commands;
  auto add = [&](auto adder) {
    const std::size_t before = app.get_subcommands({}).size();
    Action action = adder(app);
    commands.emplace_back(app.get_subcommands({})[before], std::move(action));
  };
  add(add_list);
  add(add_run);
  add(add_convergence);
  add(add_stability);
  add(add_energy);
  add(add_report);
  add(add_serve);
  add(add_mesh);
  add(add_collide);
  try {
    app.parse(argc, argv);
    set_kernel_threads(
        threads.empty()
            ? 1
            : static_cast<int>(parse_flag(
                  "--threads", threads, ParameterSpec::integer("threads", 1, 1, kMaxThreads, ""))));
    for (auto& [sub, action] : commands)
      if (sub->parsed()) return action();
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "odestudy: error: %s (see --help)\n", e.what());
    return 2;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "odestudy: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "odestudy: failed: %s\n", e.what());
    return 1;
  }
  return 2;
}

}  // namespace odestudy::app
