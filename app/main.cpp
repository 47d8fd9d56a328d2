// odestudy: the command line (app/cli.cpp).
#include "app/cli.hpp"

int main(int argc, char** argv) {
  return odestudy::app::run_cli(argc, argv);
}
