# The installed package from another project's side (package_test.cmake; label package). The
# steps share one scratch folder and run in order through fixtures: install, then the example
# and the header check (each configures and builds a small project against the installed
# package), beside the README's check, which needs no build. Package.headers_each_Slow
# compiles every header on its own (label slow, out of the default suite).
set(ODESTUDY_PACKAGE_WORK ${PROJECT_BINARY_DIR}/tests/consumer-work)
foreach(step install example headers headers_together headers_each readme)
  set(name Package.${step})
  set(labels package)
  if(step STREQUAL "headers_each")
    set(name Package.${step}_Slow)
    list(APPEND labels slow)
  endif()
  add_test(NAME ${name}
    COMMAND ${CMAKE_COMMAND} -DSTEP=${step} -DBUILD_DIR=${PROJECT_BINARY_DIR}
            -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DWORK=${ODESTUDY_PACKAGE_WORK}
            -P ${CMAKE_CURRENT_LIST_DIR}/package_test.cmake)
  set_tests_properties(${name} PROPERTIES LABELS "${labels}" TIMEOUT 600)
  if(NOT step MATCHES "^(install|readme)$")
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED odestudy_installed)
  endif()
  if(step MATCHES "^headers(_each)?$")
    set_tests_properties(${name} PROPERTIES PROCESSORS 2)  # two compilers at a time
  endif()
endforeach()
set_tests_properties(Package.install PROPERTIES FIXTURES_SETUP odestudy_installed)
