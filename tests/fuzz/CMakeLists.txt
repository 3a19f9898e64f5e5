# libFuzzer targets (clang only, FJTUNE_FUZZ=ON): the scenario reader with --set values, the log
# reader, the gains.json reader. Run them with scripts/run-fuzzers (make fuzz).
foreach(target config log gains)
  add_executable(fjtune_fuzz_${target} fuzz_main.cpp targets.cpp)
  fjtune_target_options(fjtune_fuzz_${target})
  target_compile_definitions(fjtune_fuzz_${target} PRIVATE FJTUNE_FUZZ_FN=fjtune::fuzz::${target}_input)
  target_link_libraries(fjtune_fuzz_${target} PRIVATE fjtune_core fjtune_report fjtune_log)
  target_link_options(fjtune_fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
