# Robustness analyses (sweeps, Monte Carlo, worst case by NLopt, margins) over the simulator.
find_package(NLopt REQUIRED)
add_library(fjtune_robustness src/robustness.cpp)
add_library(fjtune::robustness ALIAS fjtune_robustness)
set_target_properties(fjtune_robustness PROPERTIES EXPORT_NAME robustness)
fjtune_target_options(fjtune_robustness)
target_include_directories(fjtune_robustness PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(fjtune_robustness PUBLIC fjtune_core fjtune_analysis PRIVATE NLopt::nlopt)
