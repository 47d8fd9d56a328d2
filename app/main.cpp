// odestudy: the command line (app/cli.cpp).
#include "app/cli.hpp"
#include "odestudy/problems/network/parallel.hpp"

int main(int argc, char** argv) {
  odestudy::use_passive_waiting(argv);
  return odestudy::app::run_cli(argc, argv);
}
