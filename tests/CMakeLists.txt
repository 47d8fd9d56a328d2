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
