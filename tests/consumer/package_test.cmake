# The installed package seen from another project (ctest, label package; see tests/consumer/
# tests.cmake). One step per call:
#   cmake -DSTEP=<step> -DBUILD_DIR=<odestudy build> -DSOURCE_DIR=<odestudy source>
#         -DWORK=<scratch folder> -P package_test.cmake
# install  cmake --install of the build into WORK/prefix (removed first)
# example  configures tests/consumer/example with nothing but CMAKE_PREFIX_PATH=WORK/prefix,
#          builds and runs it, and compares its output with the run its first comment names,
#          through the installed `odestudy run --json`: status, counters and final state exactly
# headers  configures and builds tests/consumer/headers (every installed header preprocessed
#          on its own) and checks what each header includes
# headers_together  the same project compiling all installed headers in one file
# headers_each      as headers, compiling every header on its own (slow)
# readme   the README's blocks marked <!-- tests/consumer/example/FILE --> equal those files
cmake_minimum_required(VERSION 3.25)

set(prefix ${WORK}/prefix)

# Runs a command; on failure prints its output and stops with what failed.
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    list(JOIN ARGN " " command)
    message(NOTICE "${out}")
    message(FATAL_ERROR "${what} failed (${rc}): ${command}")
  endif()
endfunction()

function(step_install)
  file(REMOVE_RECURSE ${prefix})
  run("installing the build" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
endfunction()

# The project tests/consumer/<project> configured in WORK/<build> against the installed
# package (CMAKE_PREFIX_PATH and the further arguments), and built.
function(build_consumer project build)
  file(REMOVE_RECURSE ${WORK}/${build})
  run("configuring tests/consumer/${project}" ${CMAKE_COMMAND}
      -S ${SOURCE_DIR}/tests/consumer/${project} -B ${WORK}/${build}
      -DCMAKE_PREFIX_PATH=${prefix} ${ARGN})
  run("building tests/consumer/${project}" ${CMAKE_COMMAND} --build ${WORK}/${build} -j 2)
endfunction()

# A JSON number as CMake's JSON reader prints it again: 17 significant digits, ".0" on an
# integral real. The same double always gives the same text, different doubles different text.
function(normalized_number text out)
  string(JSON value GET "[${text}]" 0)
  set(${out} "${value}" PARENT_SCOPE)
endfunction()

function(step_example)
  build_consumer(example example)
  file(STRINGS ${SOURCE_DIR}/tests/consumer/example/main.cpp command REGEX "^//   odestudy run ")
  if(NOT command)
    message(FATAL_ERROR "tests/consumer/example/main.cpp names no '//   odestudy run ...' command")
  endif()
  string(REGEX REPLACE "^//   odestudy " "" command "${command}")
  separate_arguments(command UNIX_COMMAND "${command}")
  execute_process(COMMAND ${WORK}/example/spring_rk4 RESULT_VARIABLE rc OUTPUT_VARIABLE lines)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "the example exited with ${rc}:\n${lines}")
  endif()
  execute_process(COMMAND ${prefix}/bin/odestudy ${command} --json RESULT_VARIABLE rc
                  OUTPUT_VARIABLE json ERROR_VARIABLE error)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "odestudy ${command} --json exited with ${rc}: ${error}")
  endif()
  message(STATUS "the example printed:\n${lines}")

  # Every line "key value..." of the example against the JSON's key: one value or an array.
  string(REPLACE "\n" ";" lines "${lines}")
  set(compared "")
  foreach(line IN LISTS lines)
    separate_arguments(words UNIX_COMMAND "${line}")
    list(POP_FRONT words key)
    if(NOT key)
      continue()
    endif()
    string(JSON type ERROR_VARIABLE missing TYPE "${json}" ${key})
    if(missing)
      message(FATAL_ERROR "the example prints '${key}', which `odestudy run --json` has not")
    endif()
    if(type STREQUAL "ARRAY")
      string(JSON expected_length LENGTH "${json}" ${key})
      list(LENGTH words length)
      if(NOT length EQUAL expected_length)
        message(FATAL_ERROR "${key}: ${length} values, odestudy run --json has ${expected_length}")
      endif()
      set(i 0)
      foreach(word IN LISTS words)
        normalized_number("${word}" got)
        string(JSON expected GET "${json}" ${key} ${i})
        if(NOT got STREQUAL expected)
          message(FATAL_ERROR "${key}[${i}]: the example has ${got}, odestudy run ${expected}")
        endif()
        math(EXPR i "${i} + 1")
      endforeach()
    else()
      string(JSON expected GET "${json}" ${key})
      if(NOT words STREQUAL expected)
        message(FATAL_ERROR "${key}: the example has '${words}', odestudy run '${expected}'")
      endif()
    endif()
    list(APPEND compared ${key})
  endforeach()
  foreach(key status rhs_evals final_state)
    if(NOT key IN_LIST compared)
      message(FATAL_ERROR "the example did not print '${key}'")
    endif()
  endforeach()
  list(JOIN command " " command)
  list(JOIN compared ", " compared)
  message(STATUS "equal to odestudy ${command}: ${compared}")
endfunction()

# Is path inside dir (a folder)?
function(is_inside path dir out)
  string(FIND "${path}" "${dir}/" at)
  if(at EQUAL 0)
    set(${out} TRUE PARENT_SCOPE)
  else()
    set(${out} FALSE PARENT_SCOPE)
  endif()
endfunction()

# The include tree of one compile (include_tree.sh) as lines "<includer>|<included>", paths
# normalized: every header the compile read, or, with `inside` a folder, only those that a
# file inside it includes directly (and the test's source its header).
function(include_tree tree inside out)
  file(STRINGS ${tree} entries REGEX "^\\.+ ")
  set(stack "")  # stack[d - 1]: the file at depth d on the current path
  set(result "")
  foreach(entry IN LISTS entries)
    string(REGEX MATCH "^\\.+" dots "${entry}")
    string(LENGTH "${dots}" depth)
    string(REGEX REPLACE "^\\.+ " "" path "${entry}")
    cmake_path(NORMAL_PATH path)
    math(EXPR keep "${depth} - 1")
    list(SUBLIST stack 0 ${keep} stack)
    if(depth EQUAL 1)
      set(includer "<the test's source>")
      set(direct TRUE)
    else()
      math(EXPR parent "${depth} - 2")
      list(GET stack ${parent} includer)
      is_inside("${includer}" "${inside}" direct)
    endif()
    if(direct OR NOT inside)
      list(APPEND result "${includer}|${path}")
    endif()
    list(APPEND stack "${path}")
  endforeach()
  set(${out} "${result}" PARENT_SCOPE)
endfunction()

# The header check in WORK/headers_<mode>: each header preprocessed or compiled on its own,
# and what it includes checked.
function(check_headers mode)
  build_consumer(headers headers_${mode} -DMODE=${mode})
  set(build ${WORK}/headers_${mode})
  file(READ ${build}/installed_headers.txt headers)
  list(LENGTH headers count)
  file(GLOB_RECURSE trees ${build}/CMakeFiles/each.dir/*.includes)
  file(GLOB_RECURSE baseline_tree ${build}/CMakeFiles/baseline.dir/*.includes)
  list(LENGTH trees compiled)
  if(NOT compiled EQUAL count OR NOT baseline_tree)
    message(FATAL_ERROR "${count} installed headers, but ${compiled} include trees (and "
                        "'${baseline_tree}' for the standard library) in ${build}")
  endif()

  # What an installed header may include: odestudy's installed headers, headers under the
  # include directories the package puts on the compile line (its public dependencies'), and
  # the standard library's (everything the baseline reaches).
  # (The prefix's include folder itself is not: a private dependency installed into the same
  # prefix would be found there only by accident.)
  set(allowed_dirs ${prefix}/include/odestudy)
  file(READ ${build}/compile_commands.json commands)
  string(REGEX MATCHALL "(-I|-isystem )[^ \"]+" flags "${commands}")
  foreach(flag IN LISTS flags)
    string(REGEX REPLACE "^(-I|-isystem )" "" dir "${flag}")
    cmake_path(NORMAL_PATH dir)
    if(NOT dir STREQUAL "${prefix}/include")
      list(APPEND allowed_dirs ${dir})
    endif()
  endforeach()
  list(REMOVE_DUPLICATES allowed_dirs)
  include_tree(${baseline_tree} "" baseline)
  list(TRANSFORM baseline REPLACE "^[^|]*\\|" "")

  set(leaks "")
  set(checked 0)
  foreach(tree IN LISTS trees)
    include_tree(${tree} ${prefix}/include/odestudy includes)
    foreach(include IN LISTS includes)
      string(REGEX REPLACE "^[^|]*\\|" "" path "${include}")
      math(EXPR checked "${checked} + 1")
      if(path IN_LIST baseline)
        continue()
      endif()
      set(ok FALSE)
      foreach(dir IN LISTS allowed_dirs)
        is_inside("${path}" "${dir}" ok)
        if(ok)
          break()
        endif()
      endforeach()
      if(NOT ok)
        string(REPLACE "|" " includes " include "${include}")
        list(APPEND leaks "${include}")
      endif()
    endforeach()
  endforeach()
  list(REMOVE_DUPLICATES leaks)
  if(leaks)
    list(JOIN leaks "\n  " leaks)
    list(JOIN allowed_dirs ", " allowed_dirs)
    message(FATAL_ERROR "installed headers include what a user of odestudy::core does not get "
                        "(neither odestudy's nor under ${allowed_dirs} nor the standard "
                        "library):\n  ${leaks}\nMake the dependency public, or the header "
                        "private (ODESTUDY_PRIVATE_HEADERS in CMakeLists.txt).")
  endif()
  list(JOIN allowed_dirs ", " allowed_dirs)
  string(REGEX REPLACE "e$" "" done "${mode}")
  string(APPEND done "ed")  # preprocessed, compiled
  message(STATUS "${count} installed headers ${done} on their own; their ${checked} direct "
                 "includes are odestudy's, under ${allowed_dirs}, or standard")
endfunction()

function(step_headers)
  check_headers(preprocess)
endfunction()

function(step_headers_together)
  build_consumer(headers headers_together -DMODE=together)
endfunction()

function(step_headers_each)
  check_headers(compile)
endfunction()

function(step_readme)
  file(READ ${SOURCE_DIR}/README.md readme)
  foreach(file CMakeLists.txt main.cpp)
    set(label "<!-- tests/consumer/example/${file} -->")
    set(marker "${label}\n")
    string(FIND "${readme}" "${marker}" at)
    if(at LESS 0)
      message(FATAL_ERROR "README.md has no block marked ${label}")
    endif()
    string(LENGTH "${marker}" length)
    math(EXPR at "${at} + ${length}")
    string(SUBSTRING "${readme}" ${at} -1 rest)
    if(NOT rest MATCHES "^```[a-z]*\n")
      message(FATAL_ERROR "README.md: no code block right after ${label}")
    endif()
    string(FIND "${rest}" "\n" open)
    math(EXPR open "${open} + 1")
    string(SUBSTRING "${rest}" ${open} -1 rest)
    string(FIND "${rest}" "\n```\n" close)
    math(EXPR close "${close} + 1")
    string(SUBSTRING "${rest}" 0 ${close} block)
    file(READ ${SOURCE_DIR}/tests/consumer/example/${file} expected)
    if(NOT block STREQUAL expected)
      message(FATAL_ERROR "README.md's block after ${label} differs from "
                          "tests/consumer/example/${file}: copy the file into the README")
    endif()
  endforeach()
endfunction()

if(NOT STEP MATCHES "^(install|example|headers|headers_together|headers_each|readme)$")
  message(FATAL_ERROR "STEP must be install, example, headers, headers_together, headers_each "
                      "or readme, not '${STEP}'")
endif()
cmake_language(CALL step_${STEP})
