cmake_minimum_required(VERSION 3.25)
project(odestudy VERSION 0.2.0 LANGUAGES CXX)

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
include(cmake/odestudy_package.cmake)

# The library's dependencies are found with odestudy_find_package() (cmake/odestudy_package.cmake),
# so that the installed package finds those its consumers need.
odestudy_find_package(Eigen3 3.4 REQUIRED NO_MODULE)
odestudy_find_package(SUNDIALS 6.4 REQUIRED COMPONENTS cvode arkode nvecserial sunmatrixdense
  sunmatrixsparse sunlinsoldense sunlinsolklu sunlinsolpcg sunlinsolspgmr)
odestudy_find_package(fmt REQUIRED)
odestudy_find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
# CHOLMOD (SuiteSparse) for the direct solvers of the linearized implicit methods: found by
# cmake/FindCHOLMOD.cmake, installed with the package for consumers of the static library.
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
odestudy_find_package(CHOLMOD 3 REQUIRED)
# UMFPACK (SuiteSparse) for the sparse LU of the Newton methods (cmake/FindUMFPACK.cmake).
odestudy_find_package(UMFPACK 5 REQUIRED)
find_path(SPECTRA_INCLUDE_DIR Spectra/SymEigsSolver.h REQUIRED)
if(ODESTUDY_WITH_ODEINT)
  odestudy_find_package(Boost 1.74 QUIET)
endif()

set(ODESTUDY_WARNINGS -Wall -Wextra -Wpedantic)

# The core: problems, integrators and analysis. Sources are collected per folder so that a new
# problem or integrator is one new file (plus its registry line).
file(GLOB ODESTUDY_CORE_SOURCES CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/problems/*.cpp
  ${PROJECT_SOURCE_DIR}/problems/network/*.cpp
  ${PROJECT_SOURCE_DIR}/problems/cloth/*.cpp
  ${PROJECT_SOURCE_DIR}/problems/softbody/*.cpp
  ${PROJECT_SOURCE_DIR}/problems/softbodies/*.cpp
  ${PROJECT_SOURCE_DIR}/integrators/*.cpp
  ${PROJECT_SOURCE_DIR}/integrators/sundials/*.cpp
  ${PROJECT_SOURCE_DIR}/analysis/*.cpp
  ${PROJECT_SOURCE_DIR}/analysis/stability/*.cpp
  ${PROJECT_SOURCE_DIR}/mesh/*.cpp
  ${PROJECT_SOURCE_DIR}/collision/*.cpp)
if(Boost_FOUND)
  file(GLOB ODESTUDY_ODEINT_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/integrators/odeint/*.cpp)
  list(APPEND ODESTUDY_CORE_SOURCES ${ODESTUDY_ODEINT_SOURCES})
endif()

add_library(odestudy_core ${ODESTUDY_CORE_SOURCES})
add_library(odestudy::core ALIAS odestudy_core)
set_target_properties(odestudy_core PROPERTIES EXPORT_NAME core OUTPUT_NAME odestudy)
target_compile_options(odestudy_core PRIVATE ${ODESTUDY_WARNINGS})
target_compile_features(odestudy_core PUBLIC cxx_std_20)
# The exact predicates' expansion arithmetic needs every product rounded on its own, and so do
# the narrow phase's face signs, whose error bound is for one operation tree (narrow_phase.hpp).
set_source_files_properties(${PROJECT_SOURCE_DIR}/collision/predicates.cpp
  ${PROJECT_SOURCE_DIR}/collision/narrow_phase.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# The spring kernels' versions must give bitwise the same results (spring_kernels.hpp): no
# contraction into fused multiply-adds in either; the AVX2 version is compiled for AVX2 (without
# FMA) where the compiler targets x86, and chosen at run time.
set_source_files_properties(${PROJECT_SOURCE_DIR}/problems/network/spring_kernels.cpp
  PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64|i[3-6]86)$")
  set_source_files_properties(${PROJECT_SOURCE_DIR}/problems/network/spring_kernels_avx2.cpp
    PROPERTIES COMPILE_OPTIONS "-mavx2;-mno-fma;-ffp-contract=off")
endif()
# The library's headers are included as "odestudy/<folder>/<file>.hpp", in the tree as when
# installed, so that a user's own problems/ or analysis/ folder cannot shadow them. In the tree
# that prefix is a folder of the build whose entries link to the source folders.
set(ODESTUDY_LIBRARY_FOLDERS problems integrators analysis mesh collision)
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
  # nlohmann_json and Boost (below) are header-only: linked as build interface, so that the
  # installed package does not need them.
  PRIVATE fmt::fmt $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>
          SUNDIALS::cvode_shared SUNDIALS::arkode_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunmatrixdense_shared SUNDIALS::sunmatrixsparse_shared
          SUNDIALS::sunlinsoldense_shared SUNDIALS::sunlinsolklu_shared
          SUNDIALS::sunlinsolpcg_shared SUNDIALS::sunlinsolspgmr_shared CHOLMOD::CHOLMOD
          UMFPACK::UMFPACK)
# OpenMP: the cloth kernels and CG products run on all cores (deterministically, see cloth.hpp).
odestudy_find_package(OpenMP COMPONENTS CXX)
if(OpenMP_CXX_FOUND)
  target_link_libraries(odestudy_core PUBLIC OpenMP::OpenMP_CXX)
endif()
# CGAL (Debian libcgal-dev 5.5, header-only) for the mesher: Delaunay tets, surface I/O and
# queries. Only mesh/cgal/*.cpp include it, compiled as an object library folded into the core,
# so that CGAL's flags (-frounding-math for its interval arithmetic) reach no other file and
# no installed header needs CGAL's. The core links only what CGAL's exact predicates call at
# run time: GMP and MPFR (CGAL_SetupGMP.cmake's variables).
find_package(CGAL 5.5 REQUIRED)
file(GLOB ODESTUDY_CGAL_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/mesh/cgal/*.cpp)
add_library(odestudy_cgal OBJECT ${ODESTUDY_CGAL_SOURCES})
target_compile_options(odestudy_cgal PRIVATE ${ODESTUDY_WARNINGS})
target_include_directories(odestudy_cgal PRIVATE ${ODESTUDY_INCLUDE_ROOT})
target_link_libraries(odestudy_cgal PRIVATE CGAL::CGAL Eigen3::Eigen fmt::fmt)
set_target_properties(odestudy_cgal PROPERTIES POSITION_INDEPENDENT_CODE "${BUILD_SHARED_LIBS}")
target_sources(odestudy_core PRIVATE $<TARGET_OBJECTS:odestudy_cgal>)
target_link_libraries(odestudy_core PRIVATE ${GMPXX_LIBRARIES} ${MPFR_LIBRARIES} ${GMP_LIBRARIES})
if(Boost_FOUND)
  target_compile_definitions(odestudy_core PUBLIC ODESTUDY_HAVE_ODEINT=1)
  target_link_libraries(odestudy_core PRIVATE $<BUILD_INTERFACE:Boost::headers>)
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

# Install: the library, its public headers, the command line, and a CMake package exporting
# odestudy::core (cmake/odestudy_package.cmake; tests/consumer builds a project against it).
# Headers not installed: those that include a private dependency's headers or only share code
# between the library's own sources.
set(ODESTUDY_PRIVATE_HEADERS
  integrators/sundials/sundials_support.hpp  # SUNDIALS' headers
  integrators/stage_newton.hpp               # implicit-euler, implicit-midpoint: make_integrator
  integrators/two_stage_rk.hpp)              # midpoint, heun: make_integrator
set(ODESTUDY_EXPORTED_TARGETS odestudy_core)
install(TARGETS ${ODESTUDY_EXPORTED_TARGETS} EXPORT odestudyTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
odestudy_install_headers()
if(ODESTUDY_SANITIZE OR ODESTUDY_FUZZ)
  # An instrumented static library needs the sanitizer runtimes wherever it is linked, and the
  # same flags wherever its headers are compiled: Eigen's inline allocator changes under
  # -fsanitize=address (handmade aligned blocks), so a vector the library allocates and the
  # user's code frees would be freed wrongly.
  foreach(flag IN LISTS ODESTUDY_SANITIZER_FLAGS)
    string(REPLACE "," "$<COMMA>" flag "${flag}")
    target_compile_options(odestudy_core INTERFACE "$<INSTALL_INTERFACE:${flag}>")
    target_link_options(odestudy_core INTERFACE "$<INSTALL_INTERFACE:${flag}>")
  endforeach()
endif()
install(EXPORT odestudyTargets NAMESPACE odestudy:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/odestudy)
cmake_language(DEFER CALL odestudy_write_package_config)
install(TARGETS odestudy RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
