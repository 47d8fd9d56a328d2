# Sanitizer builds. Included before any target is defined, so the flags reach every target of
# the project (core, app, tests, benchmarks, fuzz target); the Debian libraries stay
# uninstrumented, which AddressSanitizer and UndefinedBehaviorSanitizer allow.
#   ODESTUDY_SANITIZE=ON  address + undefined behaviour, any undefined behaviour is fatal
#   ODESTUDY_FUZZ=ON      the same plus libFuzzer's coverage instrumentation (clang only); the
#                         fuzz target itself links -fsanitize=fuzzer (fuzz/CMakeLists.txt)
set(ODESTUDY_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined
                             -fno-omit-frame-pointer)
if(ODESTUDY_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ODESTUDY_FUZZ needs clang (libFuzzer), e.g. "
                        "-DCMAKE_CXX_COMPILER=clang++-14 or the preset 'fuzz'; "
                        "this is ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(${ODESTUDY_SANITIZER_FLAGS} -fsanitize=fuzzer-no-link)
  add_link_options(${ODESTUDY_SANITIZER_FLAGS})
elseif(ODESTUDY_SANITIZE)
  add_compile_options(${ODESTUDY_SANITIZER_FLAGS})
  # GCC's manual warns that the sanitizers raise false -Wmaybe-uninitialized warnings; g++ 12
  # gives them inside libstdc++'s <regex> and <functional> under -fsanitize=address.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
  add_link_options(${ODESTUDY_SANITIZER_FLAGS})
endif()
