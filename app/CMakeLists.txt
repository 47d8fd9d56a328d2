# The command line as a library (run_cli and the subcommands), linked by the odestudy
# executable and by the fuzz target (fuzz/).
file(GLOB ODESTUDY_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/serve/*.cpp)
list(REMOVE_ITEM ODESTUDY_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
# The job layer's MPI ranks (mpi_ranks.cpp), or the refusal of mpirun without MPI (mpi_none.cpp).
if(ODESTUDY_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  list(REMOVE_ITEM ODESTUDY_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/mpi_none.cpp)
else()
  list(REMOVE_ITEM ODESTUDY_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/mpi_ranks.cpp)
endif()
add_library(odestudy_cli STATIC ${ODESTUDY_CLI_SOURCES})
target_compile_options(odestudy_cli PRIVATE ${ODESTUDY_WARNINGS})
# The command line's own headers ("app/...") are not installed; they come from the tree.
target_include_directories(odestudy_cli PUBLIC ${PROJECT_SOURCE_DIR})
# `odestudy serve` (serve/): cpp-httplib (Debian libcpp-httplib-dev) through its pkg-config file;
# PUBLIC because the server tests use its client.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)
target_link_libraries(odestudy_cli
  PUBLIC odestudy::core CLI11::CLI11 PkgConfig::HTTPLIB Threads::Threads
  PRIVATE fmt::fmt nlohmann_json::nlohmann_json)
if(ODESTUDY_WITH_MPI)
  target_link_libraries(odestudy_cli PRIVATE MPI::MPI_CXX)
endif()
# `odestudy report` renders with the plotting script of this source tree.
target_compile_definitions(odestudy_cli PRIVATE ODESTUDY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(odestudy main.cpp)
target_compile_options(odestudy PRIVATE ${ODESTUDY_WARNINGS})
target_link_libraries(odestudy PRIVATE odestudy_cli)
