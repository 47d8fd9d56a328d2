find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB ODESTUDY_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(odestudy_tests ${ODESTUDY_TEST_SOURCES})
target_compile_options(odestudy_tests PRIVATE ${ODESTUDY_WARNINGS})
target_link_libraries(odestudy_tests PRIVATE odestudy::core fmt::fmt nlohmann_json::nlohmann_json
                                             GTest::gtest_main)
# test_serve.cpp: the server and its drag wrapper live in the command line's library.
target_link_libraries(odestudy_tests PRIVATE odestudy_cli)
target_compile_definitions(odestudy_tests PRIVATE
  ODESTUDY_CLI="$<TARGET_FILE:odestudy>"
  ODESTUDY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(odestudy_tests odestudy)
# The collision narrow phase's CGAL oracle: one translation unit, its own object library, so
# that CGAL's flags (-frounding-math) reach no other test file.
find_package(CGAL QUIET)
if(CGAL_FOUND)
  add_library(odestudy_cgal_oracle OBJECT cgal_oracle_collision.cpp)
  target_compile_options(odestudy_cgal_oracle PRIVATE ${ODESTUDY_WARNINGS})
  target_link_libraries(odestudy_cgal_oracle PRIVATE odestudy::core CGAL::CGAL GTest::gtest)
  target_link_libraries(odestudy_tests PRIVATE odestudy_cgal_oracle)
else()
  message(STATUS "CGAL not found: the collision tests run without their CGAL oracle")
endif()
# Tests whose name contains "Slow" carry the ctest label "slow" and stay out of the default run.
gtest_discover_tests(odestudy_tests
  TEST_FILTER "-*Slow*"
  DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300)
gtest_discover_tests(odestudy_tests
  TEST_FILTER "*Slow*"
  TEST_SUFFIX ".slow"
  DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS slow TIMEOUT 1800)

# The job layer (app/jobs.hpp): the codec, --jobs N, and under mpirun (label mpi) the same bytes
# as the serial run, a killed rank, a timeout. One executable linking the command line.
file(GLOB ODESTUDY_JOB_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/jobs/test_*.cpp)
add_executable(odestudy_job_tests ${ODESTUDY_JOB_TEST_SOURCES})
target_compile_options(odestudy_job_tests PRIVATE ${ODESTUDY_WARNINGS})
target_link_libraries(odestudy_job_tests PRIVATE odestudy_cli nlohmann_json::nlohmann_json
                                                 GTest::gtest_main)
target_compile_definitions(odestudy_job_tests PRIVATE
  ODESTUDY_CLI="$<TARGET_FILE:odestudy>"
  ODESTUDY_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  ODESTUDY_MPIEXEC="${MPIEXEC_EXECUTABLE}")
add_dependencies(odestudy_job_tests odestudy)
gtest_discover_tests(odestudy_job_tests
  TEST_FILTER "-Mpi.*:*Slow*"
  DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300)
if(ODESTUDY_WITH_MPI)
  gtest_discover_tests(odestudy_job_tests
    TEST_FILTER "Mpi.*:-*Slow*"
    TEST_SUFFIX ".mpi"
    DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS mpi TIMEOUT 300)
  gtest_discover_tests(odestudy_job_tests
    TEST_FILTER "Mpi.*Slow*"
    TEST_SUFFIX ".mpi.slow"
    DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS slow TIMEOUT 600)
endif()

# Browser tests of the page (web/tests/run.mjs; label browser): node runs playwright-core from
# web/package-lock.json (`npm ci` in web/) driving /usr/bin/chromium headless; each test starts
# its own `odestudy serve --port 0` and ends it and the browser however it ends. Without
# web/node_modules they are skipped (exit 77) with the reason; one at a time, as each runs a
# browser besides the server.
find_program(ODESTUDY_NODE node)
foreach(check loads gravity diverges implicit drag screenshot bad-value queue)
  if(ODESTUDY_NODE)
    add_test(NAME Browser.${check}
             COMMAND ${ODESTUDY_NODE} ${PROJECT_SOURCE_DIR}/web/tests/run.mjs ${check}
                     --cli $<TARGET_FILE:odestudy> --out ${CMAKE_CURRENT_BINARY_DIR}/browser)
  else()
    add_test(NAME Browser.${check}
             COMMAND sh -c "echo 'SKIPPED: node is not installed (scripts/setup-deps.sh installs it)'; exit 77")
  endif()
  set_tests_properties(Browser.${check} PROPERTIES
    LABELS browser SKIP_RETURN_CODE 77 TIMEOUT 300 RESOURCE_LOCK browser)
endforeach()

# The page's frame queue without a browser (node only; default suite).
if(ODESTUDY_NODE)
  add_test(NAME Web.frame_queue COMMAND ${ODESTUDY_NODE} ${PROJECT_SOURCE_DIR}/web/tests/frame_queue.test.mjs)
endif()

include(${CMAKE_CURRENT_SOURCE_DIR}/consumer/tests.cmake)
