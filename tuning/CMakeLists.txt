# Gain tuning by optimisation (NLopt).
find_package(NLopt REQUIRED)
add_library(fjtune_tuning src/tuner.cpp src/design.cpp)
add_library(fjtune::tuning ALIAS fjtune_tuning)
set_target_properties(fjtune_tuning PROPERTIES EXPORT_NAME tuning)
fjtune_target_options(fjtune_tuning)
target_include_directories(fjtune_tuning PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(fjtune_tuning PUBLIC fjtune_core fjtune_analysis PRIVATE NLopt::nlopt fmt::fmt)
