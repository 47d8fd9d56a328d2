# Every installed odestudy header against the installed package found through
# CMAKE_PREFIX_PATH and nothing else, as a user's file including it would see it. MODE:
#   preprocess  each header on its own (target `each`), preprocessed, with its include tree (-H)
#               kept beside the output (include_tree.sh), so that package_test.cmake can check
#               that it includes only odestudy's headers, a public dependency's and the
#               standard library's (on Debian every library's headers are in /usr/include:
#               compiling alone would not notice an fmt or SUNDIALS header)
#   together    all headers compiled together in one file (target `together`): the exported
#               flags, definitions and C++ standard suffice
#   compile     as preprocess, but each header compiled on its own (about 3.6 s of CPU a header,
#               ten times the preprocessing; ctest label slow)
# Also checks the version file: this minor version is found, the neighbouring ones are not.
cmake_minimum_required(VERSION 3.25)
project(odestudy_headers LANGUAGES CXX)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)  # the include directories, for the check
set(MODE preprocess CACHE STRING "preprocess, together or compile (see above)")

find_package(odestudy REQUIRED)
set(version ${odestudy_VERSION})
string(REGEX MATCH "^([0-9]+)\\.([0-9]+)" _ "${version}")
set(major ${CMAKE_MATCH_1})
set(minor ${CMAKE_MATCH_2})
math(EXPR next "${minor} + 1")
math(EXPR previous "${minor} - 1")
set(refused ${major}.${next})
if(previous GREATER_EQUAL 0)
  list(APPEND refused ${major}.${previous})
endif()
foreach(request ${major}.${minor} ${refused})
  find_package(odestudy ${request} QUIET)
  if(request IN_LIST refused AND odestudy_FOUND)
    message(FATAL_ERROR "find_package(odestudy ${request}) accepted version ${version}")
  elseif(NOT request IN_LIST refused AND NOT odestudy_FOUND)
    message(FATAL_ERROR "find_package(odestudy ${request}) refused version ${version}")
  endif()
endforeach()

get_target_property(include_dir odestudy::core INTERFACE_INCLUDE_DIRECTORIES)
file(GLOB_RECURSE headers RELATIVE ${include_dir} ${include_dir}/odestudy/*.hpp)
if(NOT headers)
  message(FATAL_ERROR "no headers under ${include_dir}/odestudy")
endif()
set(each "")
set(together "")
foreach(header IN LISTS headers)
  string(REGEX REPLACE "^odestudy/(.*)\\.hpp$" "${CMAKE_BINARY_DIR}/each/\\1.cpp" source ${header})
  file(CONFIGURE OUTPUT ${source} CONTENT "#include <${header}>\n")
  list(APPEND each ${source})
  string(APPEND together "#include <${header}>\n")
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/together.cpp CONTENT "${together}")
list(LENGTH headers count)
file(WRITE ${CMAKE_BINARY_DIR}/installed_headers.txt "${headers}")
message(STATUS "odestudy ${version}: ${count} installed headers")

if(MODE STREQUAL "together")
  add_library(together OBJECT ${CMAKE_BINARY_DIR}/together.cpp)
  target_link_libraries(together PRIVATE odestudy::core)
elseif(MODE MATCHES "^(preprocess|compile)$")
  add_library(each OBJECT ${each})
  add_library(baseline OBJECT baseline.cpp)
  set_target_properties(each baseline PROPERTIES
    CXX_COMPILER_LAUNCHER "sh;${CMAKE_CURRENT_SOURCE_DIR}/include_tree.sh")
  target_link_libraries(each PRIVATE odestudy::core)
  target_link_libraries(baseline PRIVATE odestudy::core)
  # Preprocessed only: the "objects" are preprocessed sources, linked by nothing; the include
  # trees are what the check reads.
  target_compile_options(baseline PRIVATE -E)
  if(MODE STREQUAL "preprocess")
    target_compile_options(each PRIVATE -E)
  endif()
else()
  message(FATAL_ERROR "MODE must be preprocess, together or compile, not '${MODE}'")
endif()
