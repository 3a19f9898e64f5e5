include(GoogleTest)

add_executable(fjtune_tests
  test_plant.cpp
  test_trajectory.cpp
  test_integrators.cpp
  test_controllers.cpp
  test_sensors_metrics.cpp
  test_config.cpp
  test_cli.cpp
  test_tuning.cpp
  test_identification.cpp
  test_robustness.cpp
  test_analysis.cpp
  test_fuzz_regressions.cpp
  fuzz/targets.cpp
)
target_link_libraries(fjtune_tests PRIVATE fjtune_core fjtune_report fjtune_tuning fjtune_identification fjtune_robustness fjtune_analysis fjtune_cli GTest::gtest_main fmt::fmt nlohmann_json::nlohmann_json)
target_compile_definitions(fjtune_tests PRIVATE
  FJTUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  FJTUNE_EXE="$<TARGET_FILE:fjtune>")
if(FJTUNE_SANITIZE)
  target_compile_definitions(fjtune_tests PRIVATE FJTUNE_SANITIZED=1)
endif()
add_dependencies(fjtune_tests fjtune)
gtest_discover_tests(fjtune_tests DISCOVERY_TIMEOUT 60)

# Counting allocations replaces operator new, which the address sanitizer owns: not under it.
if(NOT FJTUNE_SANITIZE)
  add_executable(fjtune_allocation_tests test_allocation.cpp)
  target_link_libraries(fjtune_allocation_tests PRIVATE fjtune_core GTest::gtest_main)
  gtest_discover_tests(fjtune_allocation_tests DISCOVERY_TIMEOUT 60)
endif()
