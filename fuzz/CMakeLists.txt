# The libFuzzer target (ODESTUDY_FUZZ=ON, clang): fuzz_cli runs `odestudy run` command lines
# (fuzz_cli.cpp). corpus/ holds the seeds; the ctest test "fuzz_cli" (label fuzz, outside the
# default suite) fuzzes for a minute from a copy of them, scripts/fuzz.sh for as long as asked.
add_executable(fuzz_cli fuzz_cli.cpp)
target_compile_options(fuzz_cli PRIVATE ${ODESTUDY_WARNINGS})
target_link_libraries(fuzz_cli PRIVATE odestudy_cli)
target_link_options(fuzz_cli PRIVATE -fsanitize=fuzzer)

set(ODESTUDY_FUZZ_WORK ${CMAKE_CURRENT_BINARY_DIR}/corpus_ctest)
add_test(NAME fuzz_cli
  COMMAND bash -c "rm -rf \"$1\" && mkdir -p \"$1\" && cp \"$2\"/* \"$1\" && exec \"$0\" \
-max_total_time=60 -timeout=30 -print_final_stats=1 \"$1\""
          $<TARGET_FILE:fuzz_cli> ${ODESTUDY_FUZZ_WORK} ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set_tests_properties(fuzz_cli PROPERTIES LABELS fuzz TIMEOUT 300)
