# Labels of the discovered tests by name (ctest reads this file after gtest_discover_tests'
# lists): `cli` for the tests that run the fjtune executable, `slow` for those make check runs
# but make test skips. Every other test keeps its label `fast`. A new test needs no line here
# unless it is slow: name a slow one in the pattern with what keeps it in make check.
set(fjtune_cli_pattern "^Cli\\.")
# The slow ones, and why make test can skip them: the whole study (make study runs it), the
# thread-count byte identity of robustness + tune + identify (Tuning. and Robustness. test thread
# independence in process), interruption timing of three commands (Ctrl-C of tune stays in make
# test), the statistics of the standard errors over seeds and the identify-then-tune round trip
# (the clean-log recovery and Cli.ExperimentThenIdentify... stay).
set(fjtune_slow_pattern "^(Cli\\.StudyWritesEveryPartAndTiesThemTogether|\
Cli\\.SameSeedGivesByteIdenticalJsonOnOneAndTwoThreads|\
Cli\\.CtrlCStopsIdentifyRobustnessAndStudyAndTheFolderCanBeReused|\
Identify\\.NoisyQuantisedLogsGiveHonestStandardErrorsOverSeeds|\
Identify\\.TuningOnTheIdentifiedModelBeatsTuningOnTheDatasheet)$")
foreach(test IN LISTS fjtune_tests_TESTS)
  if(test MATCHES "${fjtune_slow_pattern}")
    set_tests_properties("${test}" PROPERTIES LABELS slow)
  elseif(test MATCHES "${fjtune_cli_pattern}")
    set_tests_properties("${test}" PROPERTIES LABELS cli)
  endif()
endforeach()
