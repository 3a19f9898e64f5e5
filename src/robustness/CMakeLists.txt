# Robustness analyses (sweeps, Monte Carlo, worst case by NLopt, margins) over the simulator.
find_package(NLopt REQUIRED)
add_library(fjtune_robustness robustness.cpp)
add_library(fjtune::robustness ALIAS fjtune_robustness)
target_link_libraries(fjtune_robustness PUBLIC fjtune_core fjtune_analysis PRIVATE NLopt::nlopt)
