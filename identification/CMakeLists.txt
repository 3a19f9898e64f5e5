# Parameter identification from logged data: equation error (Eigen), output error (Ceres).
# Ceres is slow to compile: all of its code is in src/output_error.cpp.
find_package(Ceres REQUIRED)
# The log reader alone (no Ceres), for the fuzzer too.
add_library(fjtune_log src/log.cpp)
add_library(fjtune::log ALIAS fjtune_log)
set_target_properties(fjtune_log PROPERTIES EXPORT_NAME log)
fjtune_target_options(fjtune_log)
target_include_directories(fjtune_log PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(fjtune_log PUBLIC fjtune_core PRIVATE fmt::fmt)
add_library(fjtune_identification src/equation_error.cpp src/output_error.cpp src/adequacy.cpp)
add_library(fjtune::identification ALIAS fjtune_identification)
set_target_properties(fjtune_identification PROPERTIES EXPORT_NAME identification)
fjtune_target_options(fjtune_identification)
target_include_directories(fjtune_identification PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(fjtune_identification PUBLIC fjtune_core fjtune_log PRIVATE Ceres::ceres fmt::fmt)
