find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB ODESTUDY_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(odestudy_tests ${ODESTUDY_TEST_SOURCES})
target_compile_options(odestudy_tests PRIVATE ${ODESTUDY_WARNINGS})
target_link_libraries(odestudy_tests PRIVATE odestudy::core fmt::fmt nlohmann_json::nlohmann_json
                                             GTest::gtest_main)
target_compile_definitions(odestudy_tests PRIVATE
  ODESTUDY_CLI="$<TARGET_FILE:odestudy>"
  ODESTUDY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(odestudy_tests odestudy)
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
    PROPERTIES LABELS "mpi;slow" TIMEOUT 600)
endif()
