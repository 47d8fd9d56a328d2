find_package(benchmark REQUIRED)

# The shared support (scenes, thread count, machine ceilings, counters).
add_library(odestudy_bench_support STATIC bench_support.cpp arithmetic_avx2.cpp)
# The floors of the spring kernels' AVX2 version measure AVX2 registers (arithmetic.hpp), without
# FMA like those kernels.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64|i[3-6]86)$")
  set_source_files_properties(arithmetic_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mno-fma")
endif()
target_compile_options(odestudy_bench_support PRIVATE ${ODESTUDY_WARNINGS})
target_include_directories(odestudy_bench_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(odestudy_bench_support PUBLIC odestudy::core benchmark::benchmark)

foreach(name bench_kernels bench_steps bench_work_precision bench_mesh bench_collision
    bench_solvers)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
    add_executable(${name} ${name}.cpp)
    target_compile_options(${name} PRIVATE ${ODESTUDY_WARNINGS})
    target_link_libraries(${name} PRIVATE odestudy_bench_support fmt::fmt nlohmann_json::nlohmann_json)
  endif()
endforeach()

# bench_collision's peers, each in its own translation unit (heavy headers): FCL's broad
# phases (libfcl-dev) and CGAL's filtered tet-tet test (libcgal-dev, with CGAL's own flags).
if(TARGET bench_collision)
  find_package(fcl QUIET)
  if(fcl_FOUND)
    target_sources(bench_collision PRIVATE collision_peer_fcl.cpp)
    target_link_libraries(bench_collision PRIVATE fcl)
    target_compile_definitions(bench_collision PRIVATE ODESTUDY_HAVE_FCL=1)
  endif()
  find_package(CGAL QUIET)
  if(CGAL_FOUND)
    add_library(odestudy_bench_cgal_peer OBJECT collision_peer_cgal.cpp)
    target_compile_options(odestudy_bench_cgal_peer PRIVATE ${ODESTUDY_WARNINGS})
    target_include_directories(odestudy_bench_cgal_peer PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(odestudy_bench_cgal_peer PRIVATE odestudy::core CGAL::CGAL)
    target_link_libraries(bench_collision PRIVATE odestudy_bench_cgal_peer)
    target_compile_definitions(bench_collision PRIVATE ODESTUDY_HAVE_CGAL=1)
  endif()
endif()

# Smoke tests: each binary runs its smallest size for a moment (in the default suite).
if(ODESTUDY_BUILD_TESTS)
  set(smoke_kernels bench_kernels "--benchmark_filter=/n:16/")
  set(smoke_steps bench_steps "--benchmark_filter=/n:16/")
  set(smoke_work_precision bench_work_precision --smoke)
  set(smoke_mesh bench_mesh "--benchmark_filter=/tets:1000$")
  set(smoke_collision bench_collision "--benchmark_filter=tets:1000(/|$)|general:0")
  set(smoke_solvers bench_solvers "--benchmark_filter=fall/[a-z-]+/(cholmod|factor-pcg)/n:32/")
  foreach(smoke smoke_kernels smoke_steps smoke_work_precision smoke_mesh smoke_collision
      smoke_solvers)
    list(GET ${smoke} 0 binary)
    list(SUBLIST ${smoke} 1 -1 arguments)
    if(TARGET ${binary})
      if(NOT binary STREQUAL "bench_work_precision")
        list(APPEND arguments --benchmark_min_time=0.01)
      endif()
      add_test(NAME ${binary}_smoke COMMAND ${binary} ${arguments})
      set_tests_properties(${binary}_smoke PROPERTIES LABELS bench TIMEOUT 60)
    endif()
  endforeach()
endif()
