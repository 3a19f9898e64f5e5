include(GoogleTest)

# Every test carries one label (ctest -L): the discovered ones get theirs from labels.cmake by
# name (fast, cli: runs the fjtune executable, slow: make check only); make test runs fast and cli.
add_executable(fjtune_tests
  test_plant.cpp
  test_arm.cpp
  test_arm_tune.cpp
  test_trajectory.cpp
  test_link_control.cpp
  test_arm_link_control.cpp
  test_bldc.cpp
  test_integrators.cpp
  test_controllers.cpp
  test_sliding_family.cpp
  test_disturbance_vibration.cpp
  test_sensors_metrics.cpp
  test_friction_sensor.cpp
  test_config.cpp
  test_cli.cpp
  test_tuning.cpp
  test_design.cpp
  test_identification.cpp
  test_identify_io.cpp
  test_arm_identify.cpp
  test_robustness.cpp
  test_analysis.cpp
  test_fuzz_regressions.cpp
  test_reliability.cpp
  test_report.cpp
  test_study_contest.cpp
  fuzz/targets.cpp
)
fjtune_target_options(fjtune_tests)
target_link_libraries(fjtune_tests PRIVATE fjtune_core fjtune_report fjtune_tuning fjtune_identification fjtune_robustness fjtune_analysis fjtune_study fjtune_cli GTest::gtest_main fmt::fmt nlohmann_json::nlohmann_json)
target_compile_definitions(fjtune_tests PRIVATE
  FJTUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  FJTUNE_EXE="$<TARGET_FILE:fjtune>")
if(FJTUNE_SANITIZE)
  target_compile_definitions(fjtune_tests PRIVATE FJTUNE_SANITIZED=1)
endif()
add_dependencies(fjtune_tests fjtune)
gtest_discover_tests(fjtune_tests DISCOVERY_TIMEOUT 60)

# The batched lockstep simulation against the scalar loop, where robustness and tuning use it, and
# their split across ranks (its own executable: it builds without the long test_arm.cpp).
add_executable(fjtune_batch_tests test_batch.cpp test_batch_use.cpp test_ranks.cpp)
fjtune_target_options(fjtune_batch_tests)
target_link_libraries(fjtune_batch_tests PRIVATE fjtune_core fjtune_tuning fjtune_robustness GTest::gtest_main)
target_compile_definitions(fjtune_batch_tests PRIVATE FJTUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(fjtune_batch_tests DISCOVERY_TIMEOUT 60)

# Counting allocations replaces operator new, which the address sanitizer owns: not under it.
if(NOT FJTUNE_SANITIZE)
  add_executable(fjtune_allocation_tests test_allocation.cpp)
  fjtune_target_options(fjtune_allocation_tests)
  target_link_libraries(fjtune_allocation_tests PRIVATE fjtune_core GTest::gtest_main)
  gtest_discover_tests(fjtune_allocation_tests DISCOVERY_TIMEOUT 60)
endif()

# An external project built against the installed tree (cmake --install into a temporary
# prefix, find_package(fjtune), fjtune::simulate) and run.
if(NOT FJTUNE_SANITIZE)
  set(python_args "")
  if(TARGET fjtune_python)
    set(python_args -DPYTHON=${Python3_EXECUTABLE} -DPYTHON_DIR=${FJTUNE_PYTHON_INSTALL_DIR})
  endif()
  add_test(NAME Install.ExternalConsumerFindsAndRunsFjtune
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer-test -DGENERATOR=${CMAKE_GENERATOR}
                   -DCXX=${CMAKE_CXX_COMPILER} ${python_args} -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
  set_tests_properties(Install.ExternalConsumerFindsAndRunsFjtune PROPERTIES LABELS cli)
  # fjtune built inside another project (add_subdirectory): a second build of core and report.
  add_test(NAME Install.AddSubdirectoryBuildsTheReportLibrary
           COMMAND ${CMAKE_COMMAND} -DFJTUNE_SOURCE_DIR=${PROJECT_SOURCE_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/subdirectory-test
                   -DGENERATOR=${CMAKE_GENERATOR} -DCXX=${CMAKE_CXX_COMPILER}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/subdirectory/run.cmake)
  # The longest test of make check (a second build of core): started first (COST; tests/labels.cmake).
  set_tests_properties(Install.AddSubdirectoryBuildsTheReportLibrary PROPERTIES LABELS slow COST 400)
endif()

# The executable under mpirun (issue 13; an MPI build only): 3 ranks write the single process's files.
if(FJTUNE_HAVE_MPI)
  find_program(FJTUNE_MPIRUN NAMES mpirun mpiexec)
  if(FJTUNE_MPIRUN)
    add_test(NAME Mpi.ThreeRanksWriteTheSingleProcessFilesByteForByte
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_mpi.sh $<TARGET_FILE:fjtune> ${CMAKE_CURRENT_BINARY_DIR}/mpi-test)
    set_tests_properties(Mpi.ThreeRanksWriteTheSingleProcessFilesByteForByte PROPERTIES LABELS cli)
    # Issue 26: an MPMD launch whose ranks resolved different configurations or read different files.
    add_test(NAME Mpi.RanksThatResolvedDifferentInputsAreRefused
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_mpi_mismatch.sh $<TARGET_FILE:fjtune> ${CMAKE_CURRENT_BINARY_DIR}/mpi-mismatch-test)
    set_tests_properties(Mpi.RanksThatResolvedDifferentInputsAreRefused PROPERTIES LABELS cli SKIP_RETURN_CODE 77)
  endif()
endif()

# The batched kernel's laws on the lanes scalar are all inlined into its per-target code (no law
# function on a target's vectors compiled for the baseline: src/core/lanes-inl.h).
add_test(NAME Batch.NoLawOnTheLanesScalarIsLeftOutOfLine
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_lane_symbols.sh $<TARGET_FILE:fjtune_core>)
set_tests_properties(Batch.NoLawOnTheLanesScalarIsLeftOutOfLine PROPERTIES LABELS fast SKIP_RETURN_CODE 77)

# The bash completion against every subcommand's --help.
add_test(NAME Completion.OffersEveryFlagOfEverySubcommand
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_completion.sh $<TARGET_FILE:fjtune>
                 ${PROJECT_SOURCE_DIR}/scripts/fjtune-completion.bash)
set_tests_properties(Completion.OffersEveryFlagOfEverySubcommand PROPERTIES LABELS cli)

# The Python module, imported from the build tree, against the fjtune executable.
if(TARGET fjtune_python)
  add_test(NAME Python.ModuleMatchesTheCli
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_python.py $<TARGET_FILE:fjtune>
                   ${CMAKE_CURRENT_BINARY_DIR}/python-test)
  set_tests_properties(Python.ModuleMatchesTheCli PROPERTIES LABELS cli
                       ENVIRONMENT "PYTHONPATH=$<TARGET_FILE_DIR:fjtune_python>;PYTHONDONTWRITEBYTECODE=1")
endif()

# The examples of README.md and docs/examples.md against this build's fjtune (and Python module):
# scripts/check-readme runs each file top to bottom in one fresh folder and compares what every
# command prints with what the page shows. `slow` (make check's release pass, not make test: a few
# minutes of tuning and fitting) and `unsanitized` (not under the sanitizers either, where the same
# runs cost ten times as much; the code paths are the cli tests'). Without MPI, its block is
# skipped with a message (check-readme: CHECK_README_SKIP_MPI).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME Docs.ExamplesPrintWhatTheyShow
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check-readme $<TARGET_FILE_DIR:fjtune>
                   ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/docs/examples.md)
  set(check_readme_env "")
  if(NOT FJTUNE_HAVE_MPI)
    set(check_readme_env "CHECK_README_SKIP_MPI=this build has no MPI")
  endif()
  set_tests_properties(Docs.ExamplesPrintWhatTheyShow PROPERTIES LABELS "slow;unsanitized" COST 300 TIMEOUT 3600
                       ENVIRONMENT "${check_readme_env}")
endif()

set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_SOURCE_DIR}/labels.cmake)
