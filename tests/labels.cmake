# Labels of the discovered tests by name (ctest reads this file after the lists that
# gtest_discover_tests writes, <target>_TESTS): `slow` for those make check runs but make test
# skips, `cli` for those that run the fjtune executable, `fast` for every other. A new test file
# or test executable needs no line here unless a test is slow: then name it in the pattern, with
# why make test can do without it. The tests that are not gtest's (add_test in tests/CMakeLists.txt:
# Install., Mpi., Completion., Python., Docs.) set their LABELS there; Docs.ExamplesPrintWhatTheyShow
# (every example of README.md and docs/examples.md, run by scripts/check-readme) is slow and unsanitized.
#
# The slow ones: the whole study (make study runs it), the thread-count byte identity of
# robustness + tune + identify (Tuning. and Robustness. test thread independence in process),
# the interruption timing of three commands (Ctrl-C of tune stays in make test), the statistics
# of the standard errors over seeds, the adequacy verdict over six clean logs and the
# identify-then-tune round trip (the clean-log recovery, the fault logs' verdicts and
# Cli.ExperimentThenIdentify... stay); the arm's identifications (ArmIdentify.,
# CliArm.: each fits the coupled 2-joint arm over 20,000 samples, about 20 s of CPU apiece; the
# arm's log reader and free-set rules, ArmLog. and ArmIdentifyOptions., stay); the recoveries of the
# friction and current-sensor extensions (IdentifyExtensions.: a fit per fault, a delay search of six
# fits; IdentifyOptions. and the fault verdicts stay); two logs in one fit and a long log on windows
# (IdentifyLogs.: three fits of 30,000 rows, a 200,000-row log; the columns, units and validation stay);
# the default tune's and the robust tune's loop constraints against an independent check (two full
# tunes, 10-20 s each; the constraints' bookkeeping and the sharp-peak search stay).
set(fjtune_slow_pattern "^(Cli\\.StudyWritesEveryPartAndTiesThemTogether|\
Cli\\.SameSeedGivesByteIdenticalJsonOnOneAndTwoThreads|\
Cli\\.CtrlCStopsIdentifyRobustnessAndStudyAndTheFolderCanBeReused|\
Identify\\.NoisyQuantisedLogsGiveHonestStandardErrorsOverSeeds|\
Identify\\.TuningOnTheIdentifiedModelBeatsTuningOnTheDatasheet|\
Identify\\.CleanLogsStayAdequateOverSeedsAndIntegrators|\
ArmIdentify\\..*|CliArm\\..*|IdentifyExtensions\\..*|\
IdentifyLogs\\.TwoLogsOfOnePlantGiveSmallerStandardErrorsThanEither|\
IdentifyLogs\\.ALongLogIsFitOnWindowsSpreadOverIt|\
Tuning\\.TheDefaultTuneIsStableWithMsAtMostTwoAtTheReferenceCost|\
Tuning\\.RobustTuneIsStableWithMsAtMostTwoOnEveryPlantOfItsSet)$")
set(fjtune_cli_pattern "^Cli(Arm)?\\.")
# Also `unsanitized` (with fast or cli): make test and make check's release pass run them, but
# its sanitizer pass leaves them out (CI's 90 minutes). Each costs minutes there, and the code it
# reaches also runs sanitized in shorter tests: Ceres fits (Cli.ExperimentThenIdentify...), another
# tool's columns read (the LogColumns reader tests) and a held-out log validated
# (IdentifyLogs.AHeldOutLog...). Measured under ASan + UBSan at -O1: the columns, two
# logs and validation through the CLI 288 s (36 s in Release); the unidentifiable eta-K-J1-m1
# scaling 90 s; the fit from the nominal values without the equation-error start 80 s. Also the
# three longest release tests after those (21-37 s each there, several minutes sanitized): the
# verdicts over the fault logs (one fit each; the adequacy code runs sanitized in Adequacy.* and
# the clean-log fit), the Huber fit (Ceres' loss; the residuals are the plain fit's) and the
# lockstep chains of the batch (the sanitizer build has no lanes: its batches are the scalar
# loop, which the Batch.* tests run). And the two longest sanitized tests after those (measured in
# CI's sanitizer pass: 223 s and 130 s, a third of its CPU): the eight-parameter fit of a clean log
# and another tool's log fit; the Ceres fit, the columns and units and the report run sanitized in
# Cli.ExperimentThenIdentify... (185 s there), IdentifyLogs.AHeldOutLog... (66 s) and the
# LogColumns reader tests of test_identify_io.cpp. And the two tunes on the three-phase drive (5 s
# in Release, each of its runs 20 times a section 1 run; the drive runs sanitized in
# Cli.SimulateRunsTheThreePhaseDrive and Bldc.*).
set(fjtune_unsanitized_pattern "^(Cli\\.IdentifyReadsAnotherToolsColumnsFitsTwoLogsAndValidates|Cli\\.TuneOnTheThreePhaseDriveScoresBothPlants|\
Identify\\.CleanLogGivesEveryFreeParameterWithinOnePercent|LogColumns\\.ALogOfAnotherToolIdentifiesToTheSameParameters|\
Identify\\.TheScalingOfEtaKJ1AndM1IsReportedUnidentifiable|\
Identify\\.ConvergesFromTheNominalValuesWithoutTheEquationErrorStart|\
Identify\\.EachFaultLogIsFlaggedNamingTheChannel|Identify\\.HuberLossResistsOutliers|\
BatchUse\\.LockstepChainsAreTheOneByOneChains)$")

get_cmake_property(fjtune_variables VARIABLES)
foreach(list IN LISTS fjtune_variables)
  if(NOT list MATCHES "_TESTS$")
    continue()
  endif()
  foreach(test IN LISTS ${list})
    # (One set_tests_properties per test: ctest reads this file, and its set_property knows no tests.)
    set(cost 0)
    if(test MATCHES "${fjtune_slow_pattern}")
      # COST: a clean tree has no timings yet, and ctest -j starts the costliest first: the long
      # tests then overlap with the many short ones instead of running alone at the end.
      set(labels slow)
      set(cost 100)
    elseif(test MATCHES "${fjtune_cli_pattern}")
      set(labels cli)
    else()
      set(labels fast)
    endif()
    if(test MATCHES "${fjtune_unsanitized_pattern}")
      list(APPEND labels unsanitized)
    endif()
    set_tests_properties("${test}" PROPERTIES LABELS "${labels}" COST ${cost})
  endforeach()
endforeach()
