# A project that builds fjtune as its own part, add_subdirectory(fjtune): the report library
# (which includes the generated fjtune/version.hpp) compiles and links into its executable.
cmake_minimum_required(VERSION 3.25)
project(fjtune_subdirectory_consumer LANGUAGES C CXX)
add_subdirectory(${FJTUNE_SOURCE_DIR} fjtune EXCLUDE_FROM_ALL)
add_executable(app_report app_report.cpp)
target_link_libraries(app_report PRIVATE fjtune::report)
