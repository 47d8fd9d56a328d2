cmake_minimum_required(VERSION 3.25)
project(odestudy VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ODESTUDY_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ODESTUDY_BUILD_BENCH "Build the Google Benchmark binaries" ON)
option(ODESTUDY_WITH_ODEINT "Register the Boost.Odeint peer when Boost is found" ON)
option(ODESTUDY_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ODESTUDY_FUZZ "Build the libFuzzer target fuzz/ (clang only; implies the sanitizers)" OFF)
# MPI: `mpirun -n K odestudy report|convergence|stability|energy` hands the jobs out across
# ranks (app/jobs.hpp); on by default when an MPI (Open MPI: libopenmpi-dev) is found.
# The C interface from C++ (MPI_CXX_SKIP_MPICXX: not the deprecated C++ bindings).
set(MPI_CXX_SKIP_MPICXX ON)
find_package(MPI QUIET COMPONENTS CXX)
option(ODESTUDY_WITH_MPI "Run the command line's jobs across MPI ranks under mpirun" ${MPI_CXX_FOUND})
include(cmake/sanitizers.cmake)

include(GNUInstallDirs)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS 6.4 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_path(SPECTRA_INCLUDE_DIR Spectra/SymEigsSolver.h REQUIRED)
if(ODESTUDY_WITH_ODEINT)
  find_package(Boost 1.74 QUIET)
endif()

set(ODESTUDY_WARNINGS -Wall -Wextra -Wpedantic)

# The core: problems, integrators and analysis. Sources are collected per folder so that a new
# problem or integrator is one new file (plus its registry line).
file(GLOB ODESTUDY_CORE_SOURCES CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/problems/*.cpp
  ${PROJECT_SOURCE_DIR}/problems/cloth/*.cpp
  ${PROJECT_SOURCE_DIR}/integrators/*.cpp
  ${PROJECT_SOURCE_DIR}/integrators/sundials/*.cpp
  ${PROJECT_SOURCE_DIR}/analysis/*.cpp)
if(Boost_FOUND)
  file(GLOB ODESTUDY_ODEINT_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/integrators/odeint/*.cpp)
  list(APPEND ODESTUDY_CORE_SOURCES ${ODESTUDY_ODEINT_SOURCES})
endif()

add_library(odestudy_core ${ODESTUDY_CORE_SOURCES})
add_library(odestudy::core ALIAS odestudy_core)
set_target_properties(odestudy_core PROPERTIES EXPORT_NAME core OUTPUT_NAME odestudy)
target_compile_options(odestudy_core PRIVATE ${ODESTUDY_WARNINGS})
# The library's headers are included as "odestudy/<folder>/<file>.hpp", in the tree as when
# installed, so that a user's own problems/ or analysis/ folder cannot shadow them. In the tree
# that prefix is a folder of the build whose entries link to the source folders.
set(ODESTUDY_LIBRARY_FOLDERS problems integrators analysis)
set(ODESTUDY_INCLUDE_ROOT ${PROJECT_BINARY_DIR}/include)
file(MAKE_DIRECTORY ${ODESTUDY_INCLUDE_ROOT}/odestudy)
foreach(folder ${ODESTUDY_LIBRARY_FOLDERS})
  file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${folder} ${ODESTUDY_INCLUDE_ROOT}/odestudy/${folder} SYMBOLIC)
endforeach()
target_include_directories(odestudy_core PUBLIC
  $<BUILD_INTERFACE:${ODESTUDY_INCLUDE_ROOT}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(odestudy_core SYSTEM PRIVATE ${SPECTRA_INCLUDE_DIR})
target_link_libraries(odestudy_core
  PUBLIC Eigen3::Eigen
  PRIVATE fmt::fmt nlohmann_json::nlohmann_json
          SUNDIALS::cvode_shared SUNDIALS::arkode_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunmatrixdense_shared SUNDIALS::sunmatrixsparse_shared
          SUNDIALS::sunlinsoldense_shared SUNDIALS::sunlinsolklu_shared
          SUNDIALS::sunlinsolpcg_shared SUNDIALS::sunlinsolspgmr_shared)
# OpenMP: the cloth kernels and CG products run on all cores (deterministically, see cloth.hpp).
find_package(OpenMP)
if(OpenMP_CXX_FOUND)
  target_link_libraries(odestudy_core PUBLIC OpenMP::OpenMP_CXX)
endif()
if(Boost_FOUND)
  target_compile_definitions(odestudy_core PUBLIC ODESTUDY_HAVE_ODEINT=1)
  target_link_libraries(odestudy_core PRIVATE Boost::headers)
endif()

add_subdirectory(app)
if(ODESTUDY_BUILD_TESTS OR ODESTUDY_FUZZ)
  enable_testing()
endif()
if(ODESTUDY_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(ODESTUDY_FUZZ)
  add_subdirectory(fuzz)
endif()
if(ODESTUDY_BUILD_BENCH AND EXISTS ${PROJECT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()

# Install: the library, its headers, and an exported odestudy::core target.
install(TARGETS odestudy_core EXPORT odestudyTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${ODESTUDY_LIBRARY_FOLDERS}
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/odestudy FILES_MATCHING PATTERN "*.hpp")
install(EXPORT odestudyTargets NAMESPACE odestudy:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/odestudy)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/odestudyConfig.cmake.in
  ${PROJECT_BINARY_DIR}/odestudyConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/odestudy)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/odestudyConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/odestudyConfig.cmake ${PROJECT_BINARY_DIR}/odestudyConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/odestudy)
install(TARGETS odestudy RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
